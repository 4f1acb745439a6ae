# The safety-aware reward (source §4.3): SOM indicator extraction, then the reward spec.


rule som:
    input:
        logs=out("clean/logs.parquet"),
        selected=out("screen/selected.json"),
        channels=out("clean/channels.csv"),
    output:
        contributions=out("som/contributions.csv"),
        planes=report(
            out("som/planes.png"), category="3 Reward", caption="../report/som.rst"
        ),
    log:
        out("logs/som.log"),
    benchmark:
        out("benchmarks/som.tsv")
    priority: PRIORITY["som"]
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        py=PY,
        cli=stage_args("som", "som"),
    shell:
        "{params.py} -m pplc som {params.cli} 2> {log}"


rule reward:
    input:
        logs=out("clean/logs.parquet"),
        channels=out("clean/channels.csv"),
        contributions=out("som/contributions.csv"),
    output:
        spec=out("reward/spec.json"),
        baseline=out("reward/operator_baseline.json"),
        fig=report(
            out("reward/operator_reward.png"),
            category="3 Reward",
            caption="../report/reward.rst",
        ),
    log:
        out("logs/reward.log"),
    benchmark:
        out("benchmarks/reward.tsv")
    priority: PRIORITY["reward"]
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        py=PY,
        cli=stage_args("reward", "reward"),
    shell:
        "{params.py} -m pplc reward {params.cli} 2> {log}"
