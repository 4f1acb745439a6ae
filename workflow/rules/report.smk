# The report (last step): the source's tables beside PPLC's, the evaluation, every figure.
# `make report` renders Snakemake's HTML report from the report(...) outputs of all rules;
# workflow.rst is its front page.

from pplc.report.stage import CSVS as REPORT_TABLES


report: "../report/workflow.rst"


REPORT_FIGURES = [
    out("eval/fig13_learned.png"),
    out("eval/production_violations.png"),
    out("screen/fig10.png"),
    out("sdae/reconstruction.png"),
    out("som/planes.png"),
    out("dynamics/fig11.png"),
    out("agents/fig12.png"),
    out("reward/operator_reward.png"),
]
if USE_PLANT:  # only the embedded dredger has a plant to evaluate on and its own Fig. 9
    REPORT_FIGURES += [
        out("eval/fig13_plant.png"),
        out("eval/validity.png"),
        out("raw/fig9.png"),
    ]


def report_plant_inputs(wildcards):
    """The learned-against-plant validity table, which only the embedded dredger has."""
    return {"validity": out("eval/validity.csv")} if USE_PLANT else {}


rule report:
    input:
        unpack(report_plant_inputs),
        selected=out("screen/selected.json"),
        scores=out("screen/scores.csv"),
        sdae=out("sdae/metrics.json"),
        som=out("som/contributions.csv"),
        dynamics=expand(
            out("dynamics/{arch}/metrics.json"), arch=config["dynamics"]["archs"]
        ),
        agents=expand(
            out("agents/{algo}/seed{seed}/metrics.json"), algo=ALGOS, seed=SEEDS
        ),
        agents_summary=out("agents/summary.csv"),
        summary=out("eval/summary.csv"),
        figures=REPORT_FIGURES,
    output:
        report=out("report/report.md"),
        tables=[out(f"report/{name}.csv") for name in REPORT_TABLES],
    log:
        out("logs/report.log"),
    benchmark:
        out("benchmarks/report.tsv")
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        py=PY,
        cli=stage_args("report", "report", benchmarks="benchmarks"),
    shell:
        "{params.py} -m pplc report {params.cli} 2> {log}"
