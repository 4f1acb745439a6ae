# Evaluation (source §5.3, Fig. 13): the operator, the PI loop, DDPG, TD3 and the offline
# baselines from the same held-out starts, on the learned model and (for the embedded dredger's
# logs) on the plant. One rollouts job per controller, so that all but TD3's run while TD3 is
# still training; the validity of the learned model is a job of its own; `evaluate` merges.


def world_inputs():
    """The learned world every evaluation job loads."""
    return {
        "codes": out("sdae/codes.parquet"),
        "sdae": out("sdae/model.pt"),
        "dynamics": out("dynamics/improved/model.pt"),
        "reward": out("reward/spec.json"),
        "channels": out("clean/channels.csv"),
    }


def base_controller(controller):
    """The controller inside the predictive guard: ``td3+guard`` → ``td3``."""
    return controller.removesuffix("+guard")


def controller_policies(controller):
    """The policy files of one controller (every seed of an algorithm); none for operator and PI."""
    controller = base_controller(controller)
    if controller in ALGOS:
        return expand(out("agents/{c}/seed{seed}/policy.pt"), c=controller, seed=SEEDS)
    if controller in OFFLINE_ALGOS:
        return expand(
            out("offline/{c}/seed{seed}/policy.pt"), c=controller, seed=OFFLINE_SEEDS
        )
    return []


def rollouts_threads(wildcards):
    """Cores of one rollouts job: LAST_EVAL_THREADS for the last agent's, evaluate.threads else."""
    if wildcards.controller == LAST_AGENT:
        return LAST_EVAL_THREADS
    return config["evaluate"]["threads"]


def rollouts_inputs(wildcards):
    """The world, the controller (its policies or the PI loop), and the plant's summary when the logs are its."""
    inputs = {
        **world_inputs(),
        "ingest_report": out("clean/report.json"),
        "logs": out("clean/logs.parquet"),
    }
    policies = controller_policies(wildcards.controller)
    if policies:
        inputs["policies"] = policies
    if base_controller(wildcards.controller) == "pi":
        inputs["pi"] = out("pi/controller.json")
    if wildcards.controller in GUARDED:
        inputs["forecast"] = out("forecast/model.json")
    if USE_PLANT:
        inputs["summary"] = out("raw/summary.json")
    return inputs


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


rule forecast:
    input:
        logs=out("clean/logs.parquet"),
        channels=out("clean/channels.csv"),
        reward=out("reward/spec.json"),
    output:
        model=out("forecast/model.json"),
        metrics=out("forecast/metrics.json"),
    log:
        out("logs/forecast.log"),
    benchmark:
        out("benchmarks/forecast.tsv")
    threads: 1
    resources:
        mem_mb=1500,
        runtime=10,
    params:
        py=PY,
        cli=stage_args("forecast", "forecast"),
    shell:
        "{params.py} -m pplc forecast {params.cli} 2> {log}"


rule evaluate_rollouts:
    input:
        unpack(rollouts_inputs),
    output:
        out("eval/parts/{controller}.parquet"),
    log:
        out("logs/evaluate_rollouts_{controller}.log"),
    benchmark:
        out("benchmarks/evaluate_rollouts_{controller}.tsv")
    wildcard_constraints:
        controller="|".join(re.escape(c) for c in EVAL_CONTROLLERS),
    # The last agent's job is on the critical path: it goes first, and with nothing else left to
    # run it forks its plant rollouts over LAST_EVAL_THREADS cores. The others run on the core the
    # shorter training jobs leave free, so each takes evaluate.threads (1) cores.
    priority: lambda wildcards: PRIORITY["evaluate"] if wildcards.controller == LAST_AGENT else 0
    threads: rollouts_threads
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        py=PY,
        cli=stage_args("evaluate-rollouts", "eval/parts"),
    shell:
        "{params.py} -m pplc evaluate-rollouts {params.cli} 2> {log}"


rule evaluate_validity:
    input:
        **world_inputs(),
        summary=out("raw/summary.json"),
    output:
        validity=out("eval/validity.csv"),
        validity_png=report(
            out("eval/validity.png"),
            category="6 Evaluation",
            caption="../report/validity.rst",
        ),
    log:
        out("logs/evaluate_validity.log"),
    benchmark:
        out("benchmarks/evaluate_validity.tsv")
    threads: 1
    resources:
        mem_mb=1500,
        runtime=15,
    params:
        py=PY,
        cli=stage_args("evaluate-validity", "eval"),
    shell:
        "{params.py} -m pplc evaluate-validity {params.cli} 2> {log}"


def eval_plant_outputs():
    """Fig. 13 and one start's hour on the plant: only when the logs are the plant's."""
    if not USE_PLANT:
        return {}
    return {
        "fig13_plant": report(
            out("eval/fig13_plant.png"),
            category="6 Evaluation",
            caption="../report/fig13_plant.rst",
        ),
        "hour_plant": report(
            out("eval/hour_plant.png"),
            category="6 Evaluation",
            caption="../report/hour_plant.rst",
        ),
    }


rule evaluate:
    input:
        parts=expand(
            out("eval/parts/{controller}.parquet"), controller=EVAL_CONTROLLERS
        ),
        reward=out("reward/spec.json"),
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
    threads: 1
    resources:
        mem_mb=3000,
        runtime=15,
    params:
        py=PY,
        cli=stage_args("evaluate", "eval"),
    shell:
        "{params.py} -m pplc evaluate {params.cli} 2> {log}"
