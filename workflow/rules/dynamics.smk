# Dynamics prediction (source §3.2, §4.2): the improved CNN against the conventional one.


rule dynamics:
    input:
        codes=out("sdae/codes.parquet"),
        sdae=out("sdae/model.pt"),
        channels=out("clean/channels.csv"),
        reward=out("reward/spec.json"),
        logs=out("clean/logs.parquet"),
    output:
        model=out("dynamics/{arch}/model.pt"),
        metrics=out("dynamics/{arch}/metrics.json"),
        curve=out("dynamics/{arch}/curve.csv"),
        fig11=out("dynamics/{arch}/fig11.png"),
    log:
        out("logs/dynamics_{arch}.log"),
    benchmark:
        out("benchmarks/dynamics_{arch}.tsv")
    wildcard_constraints:
        arch="improved|conventional",
    priority: lambda wildcards: PRIORITY.get(wildcards.arch, 0)
    # the agents wait for the improved ensemble: it gets the configured threads
    threads: lambda wildcards: config["dynamics"]["threads"] if wildcards.arch == "improved" else 1
    resources:
        mem_mb=3500,
        runtime=60,
    params:
        py=PY,
        cli=stage_args(
            "dynamics", "dynamics/{arch}", checkpoint="cache/dynamics/{arch}"
        ),
    shell:
        "{params.py} -m pplc dynamics {params.cli} 2> {log}"


rule dynamics_compare:
    input:
        curves=expand(
            out("dynamics/{arch}/curve.csv"), arch=config["dynamics"]["archs"]
        ),
    output:
        fig11=report(
            out("dynamics/fig11.png"),
            category="4 Dynamics",
            caption="../report/fig11.rst",
        ),
    log:
        out("logs/dynamics_compare.log"),
    benchmark:
        out("benchmarks/dynamics_compare.tsv")
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        py=PY,
        cli=stage_args("dynamics-compare", "dynamics"),
    shell:
        "{params.py} -m pplc dynamics-compare {params.cli} 2> {log}"
