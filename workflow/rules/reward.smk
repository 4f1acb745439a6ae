# The safety-aware reward (source §4.3): SOM indicator extraction, then the reward spec.


rule som:
    input:
        logs=out("clean/logs.parquet"),
        selected=out("screen/selected.json"),
    output:
        contributions=out("som/contributions.csv"),
        planes=report(
            out("som/planes.png"), category="3 Reward", caption="../report/som.rst"
        ),
    log:
        out("logs/som.log"),
    benchmark:
        out("benchmarks/som.tsv")
    threads: 1
    params:
        som=as_json(config["som"]),
        seed=config["seed"],
        train_fraction=config["train_fraction"],
        track=track("som"),
        clean=out("clean"),
        outdir=out("som"),
    shell:
        "{PY} -m pplc som {params.clean} {input.selected} {params.outdir} --seed {params.seed} "
        "--train-fraction {params.train_fraction} --params {params.som} {params.track} 2> {log}"


rule reward:
    input:
        logs=out("clean/logs.parquet"),
        selected=out("screen/selected.json"),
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
    threads: 1
    params:
        reward=as_json(config["reward"]),
        train_fraction=config["train_fraction"],
        track=track("reward"),
        clean=out("clean"),
        som=out("som"),
        outdir=out("reward"),
    shell:
        "{PY} -m pplc reward {params.clean} {input.selected} {params.som} {params.outdir} "
        "--train-fraction {params.train_fraction} --params {params.reward} {params.track} 2> {log}"
