# Dynamics prediction (source §3.2, §4.2): the improved CNN against the conventional one.


def dynamics_params(wildcards):
    """Hyper-parameters of one arch; the conventional baseline is a single model."""
    params = {
        k: v for k, v in config["dynamics"].items() if k not in ("archs", "threads")
    }
    if wildcards.arch == "conventional":
        params.pop("ensemble", None)
    return as_json(params)


rule dynamics:
    input:
        codes=out("sdae/codes.parquet"),
        model=out("sdae/model.pt"),
        selected=out("screen/selected.json"),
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
    threads: config["dynamics"]["threads"]
    params:
        hp=dynamics_params,
        seed=config["seed"],
        window=config["window"],
        track=lambda wc: track("dynamics", {"arch": wc.arch}),
        sdae=out("sdae"),
        outdir=lambda wc: out(f"dynamics/{wc.arch}"),
    shell:
        "{PY} -m pplc dynamics {params.sdae} {params.outdir} --arch {wildcards.arch} "
        "--seed {params.seed} --window {params.window} --threads {threads} "
        "--params {params.hp} {params.track} 2> {log}"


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
    params:
        track=track("dynamics_compare"),
    shell:
        "{PY} -m pplc dynamics-compare {input.curves} --out {output.fig11} {params.track} 2> {log}"
