# Preprocessing (source §3.1): correlation screening and the stacked denoising autoencoder.


rule screen:
    input:
        logs=out("clean/logs.parquet"),
        report=out("clean/report.json"),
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
    threads: config["screen"]["threads"]
    params:
        screen=as_json(config["screen"]),
        train_fraction=config["train_fraction"],
        track=track("screen"),
        clean=out("clean"),
        outdir=out("screen"),
    shell:
        "{PY} -m pplc screen {params.clean} {params.outdir} --threads {threads} "
        "--train-fraction {params.train_fraction} --params {params.screen} {params.track} 2> {log}"


rule sdae:
    input:
        logs=out("clean/logs.parquet"),
        selected=out("screen/selected.json"),
    output:
        model=out("sdae/model.pt"),
        codes=out("sdae/codes.parquet"),
        metrics=out("sdae/metrics.json"),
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
    params:
        sdae=as_json(config["sdae"]),
        seed=config["seed"],
        train_fraction=config["train_fraction"],
        track=track("sdae"),
        clean=out("clean"),
        outdir=out("sdae"),
    shell:
        "{PY} -m pplc sdae {params.clean} {input.selected} {params.outdir} --seed {params.seed} "
        "--threads {threads} --train-fraction {params.train_fraction} --params {params.sdae} "
        "{params.track} 2> {log}"
