# Evaluation (source §5.3, Fig. 13): the operator, the PI loop, DDPG and TD3 from the same
# held-out starts, on the learned model and (for the embedded dredger's logs) on the plant.


def eval_inputs(wildcards):
    """The learned world, every policy, the PI loop, and the plant's summary when the logs are its."""
    inputs = {
        "codes": out("sdae/codes.parquet"),
        "sdae": out("sdae/model.pt"),
        "dynamics": out("dynamics/improved/model.pt"),
        "reward": out("reward/spec.json"),
        "channels": out("clean/channels.csv"),
        "policies": expand(
            out("agents/{algo}/seed{seed}/policy.pt"), algo=ALGOS, seed=SEEDS
        )
        + expand(
            out("offline/{algo}/seed{seed}/policy.pt"),
            algo=OFFLINE_ALGOS,
            seed=OFFLINE_SEEDS,
        ),
        "ingest_report": out("clean/report.json"),
        "logs": out("clean/logs.parquet"),
        "pi": out("pi/controller.json"),
    }
    if USE_PLANT:
        inputs["summary"] = out("raw/summary.json")
    return inputs


def eval_plant_outputs():
    """Fig. 13 on the plant and the validity table: only when the logs are the plant's."""
    if not USE_PLANT:
        return {}
    return {
        "fig13_plant": report(
            out("eval/fig13_plant.png"),
            category="6 Evaluation",
            caption="../report/fig13_plant.rst",
        ),
        "validity": out("eval/validity.csv"),
        "validity_png": report(
            out("eval/validity.png"),
            category="6 Evaluation",
            caption="../report/validity.rst",
        ),
    }


rule pi:
    input:
        logs=out("clean/logs.parquet"),
        reward=out("reward/spec.json"),
        channels=out("clean/channels.csv"),
        report=out("clean/report.json"),
        policy=out(f"agents/{PI_POLICY_ALGO}/seed{SEEDS[0]}/policy.pt"),
    output:
        controller=out("pi/controller.json"),
    log:
        out("logs/pi.log"),
    benchmark:
        out("benchmarks/pi.tsv")
    threads: 1
    resources:
        mem_mb=1500,
        runtime=15,
    params:
        py=PY,
        cli=stage_args("pi", "pi"),
    shell:
        "{params.py} -m pplc pi {params.cli} 2> {log}"


rule evaluate:
    input:
        unpack(eval_inputs),
    output:
        **eval_plant_outputs(),
        summary=out("eval/summary.csv"),
        rollouts=out("eval/rollouts.parquet"),
        fig13_learned=report(
            out("eval/fig13_learned.png"),
            category="6 Evaluation",
            caption="../report/fig13_learned.rst",
        ),
        production_violations=report(
            out("eval/production_violations.png"),
            category="6 Evaluation",
            caption="../report/production_violations.rst",
        ),
    log:
        out("logs/evaluate.log"),
    benchmark:
        out("benchmarks/evaluate.tsv")
    priority: PRIORITY["evaluate"]
    threads: config["evaluate"]["threads"]
    resources:
        mem_mb=2000,
        runtime=60,
    params:
        py=PY,
        cli=stage_args("evaluate", "eval"),
    shell:
        "{params.py} -m pplc evaluate {params.cli} 2> {log}"
