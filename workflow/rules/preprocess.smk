# Preprocessing (source §3.1): correlation screening and the stacked denoising autoencoder.


# MIC per group of candidate channels, one job each (screen.groups): on a cluster they spread
# over nodes. The screen merges them with the Pearson scores and the selection.
rule screen_mic:
    input:
        logs=out("clean/logs.parquet"),
        channels=out("clean/channels.csv"),
    output:
        out("screen/mic/{group}.csv"),
    log:
        out("logs/screen_mic_{group}.log"),
    benchmark:
        out("benchmarks/screen_mic_{group}.tsv")
    wildcard_constraints:
        group=r"\d+",
    threads: config["screen"]["threads"]
    resources:
        mem_mb=1500,
        runtime=60,
    params:
        py=PY,
        cli=stage_args("screen-mic", "screen/mic", cache="cache/screen"),
    shell:
        "{params.py} -m pplc screen-mic {params.cli} 2> {log}"


rule screen:
    input:
        logs=out("clean/logs.parquet"),
        channels=out("clean/channels.csv"),
        mic=expand(out("screen/mic/{group}.csv"), group=SCREEN_GROUPS),
    output:
        scores=out("screen/scores.csv"),
        selected=out("screen/selected.json"),
        fig10=report(
            out("screen/fig10.png"),
            category="2 Preprocessing",
            caption="../report/fig10.rst",
        ),
    log:
        out("logs/screen.log"),
    benchmark:
        out("benchmarks/screen.tsv")
    resources:
        mem_mb=1500,
        runtime=60,
    params:
        py=PY,
        cli=stage_args("screen", "screen", cache="cache/screen"),
    shell:
        "{params.py} -m pplc screen {params.cli} 2> {log}"


rule sdae:
    input:
        logs=out("clean/logs.parquet"),
        selected=out("screen/selected.json"),
        channels=out("clean/channels.csv"),
        reward=out("reward/spec.json"),
    output:
        model=out("sdae/model.pt"),
        codes=out("sdae/codes.parquet"),
        metrics=out("sdae/metrics.json"),
        curve=out("sdae/curve.csv"),
        reconstruction=report(
            out("sdae/reconstruction.png"),
            category="2 Preprocessing",
            caption="../report/sdae.rst",
        ),
    log:
        out("logs/sdae.log"),
    benchmark:
        out("benchmarks/sdae.tsv")
    threads: config["sdae"]["threads"]
    resources:
        mem_mb=1500,
        runtime=30,
    params:
        py=PY,
        cli=stage_args("sdae", "sdae"),
    shell:
        "{params.py} -m pplc sdae {params.cli} 2> {log}"
