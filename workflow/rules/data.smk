# Raw logs (embedded dredger or the user's file) and their cleaning (source §5.1).


rule simulate:
    output:
        logs=out("raw/logs.parquet"),
        channels=out("raw/channels.csv"),
        fig9=report(
            out("raw/fig9.png"), category="1 Logs", caption="../report/fig9.rst"
        ),
    log:
        out("logs/simulate.log"),
    benchmark:
        out("benchmarks/simulate.tsv")
    threads: 1
    params:
        plant=as_json(config["plant"]),
        hours=config["simulate"]["hours"],
        seed=config["simulate"]["seed"],
        track=track("simulate"),
        outdir=out("raw"),
    shell:
        "{PY} -m pplc simulate {params.outdir} --hours {params.hours} --seed {params.seed} "
        "--params {params.plant} {params.track} 2> {log}"


def ingest_inputs(wildcards):
    if USE_PLANT:
        return {"logs": out("raw/logs.parquet"), "channels": out("raw/channels.csv")}
    inputs = {"logs": config["data"]["path"]}
    if config["data"].get("channels"):
        inputs["channels"] = config["data"]["channels"]
    return inputs


def ingest_roles(wildcards, input):
    """Role options: from the channel table for the plant, from the config for user data."""
    args = (
        f"--channels {shlex.quote(input.channels)} "
        if "channels" in input.keys()
        else ""
    )
    if USE_PLANT:
        return args
    d = config["data"]
    args += f"--timestamp {shlex.quote(d['timestamp'])} --target {shlex.quote(d['target'])} "
    args += f"--action {shlex.quote(d['action'])} "
    for concern, column in d["safety"].items():
        args += f"--{concern.replace('_', '-')} {shlex.quote(column)} "
    return args


rule ingest:
    input:
        unpack(ingest_inputs),
    output:
        logs=out("clean/logs.parquet"),
        channels=out("clean/channels.csv"),
        report=out("clean/report.json"),
    log:
        out("logs/ingest.log"),
    benchmark:
        out("benchmarks/ingest.tsv")
    threads: 1
    params:
        roles=ingest_roles,
        ingest=as_json(config["ingest"]),
        window=config["window"],
        train_fraction=config["train_fraction"],
        track=track("ingest"),
        outdir=out("clean"),
    shell:
        "{PY} -m pplc ingest {input.logs} {params.outdir} {params.roles}"
        "--window {params.window} --train-fraction {params.train_fraction} "
        "--params {params.ingest} {params.track} 2> {log}"
