# Raw logs (embedded dredger or the user's file) and their cleaning (source §5.1).


rule simulate:
    output:
        logs=out("raw/logs.parquet"),
        channels=out("raw/channels.csv"),
        summary=out("raw/summary.json"),
        subsystems=directory(out("raw/subsystems")),
        fig9=report(
            out("raw/fig9.png"), category="1 Logs", caption="../report/fig9.rst"
        ),
    log:
        out("logs/simulate.log"),
    benchmark:
        out("benchmarks/simulate.tsv")
    threads: 1
    resources:
        mem_mb=1500,
        runtime=30,
    params:
        py=PY,
        cli=stage_args("simulate", "raw", seed=config["simulate"]["seed"]),
    shell:
        "{params.py} -m pplc simulate {params.cli} 2> {log}"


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
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        py=PY,
        cli=stage_args("ingest", "clean"),
    shell:
        "{params.py} -m pplc ingest {params.cli} 2> {log}"
