import json
import re
import shlex
import sys

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version

from pplc import stages
from pplc.config import config_hash, job_params, validate_config
from pplc.io import UserInputError

min_version("9.0")


# The schema (generated from the stages' Params: workflow/schemas/config.schema.yaml)
# fills in defaults and rejects unknown keys; the message names the offending key.
try:
    validate_config(config)
except UserInputError as exc:
    raise WorkflowError(str(exc)) from None

RESULTS = config["results"].rstrip("/")
EXPERIMENT = config["experiment"]
# Rules call the package with the interpreter that runs Snakemake (the venv's).
PY = shlex.quote(sys.executable)
CONFIG_HASH = config_hash(config)
USE_PLANT = config["data"] == "plant"
SEEDS = config["agents"]["seeds"]
ALGOS = config["agents"]["algos"]
OFFLINE_SEEDS = config["offline"]["seeds"]
OFFLINE_ALGOS = config["offline"]["algos"]
SCREEN_GROUPS = range(config["screen"]["groups"])
# The study's critical path is simulate, ingest, screen, sdae, the improved ensemble, TD3 (the
# longest job), the evaluation and the report. Where Snakemake has more ready jobs than cores,
# it starts the higher priority first: the short SOM and reward jobs that the agents wait for,
# then the improved ensemble (on both cores) before the conventional model, and TD3 before
# DDPG; the conventional model then trains beside TD3 once DDPG is done.
PRIORITY = {"som": 3, "reward": 3, "improved": 2, "td3": 2, "ddpg": 1, "evaluate": 1}
# The PI fit takes the action map of a policy (every policy has the world's): that of the
# shorter job, so the fit runs while TD3 is still training.
PI_POLICY_ALGO = "ddpg" if "ddpg" in ALGOS else ALGOS[0]
# The controllers the evaluation compares, one rollouts job each. The job of the agent that trains
# longest (TD3) is the one on the critical path; the others run beside its training.
EVAL_CONTROLLERS = ["operator", "pi", *ALGOS, *OFFLINE_ALGOS]
# Controllers also run inside the predictive guard (NAME+guard), on the plant only.
GUARDED = [
    f"{c}+guard"
    for c in config["evaluate"]["guarded"]
    if USE_PLANT and c in EVAL_CONTROLLERS[1:]
]
EVAL_CONTROLLERS += GUARDED
LAST_AGENT = "td3" if "td3" in ALGOS else ALGOS[-1]
# Its rollouts job runs alone after the training (Snakemake gives it fewer on fewer cores).
LAST_EVAL_THREADS = max(config["evaluate"]["threads"], 2)


def out(path):
    """A path under the results root."""
    return f"{RESULTS}/{path}"


def stage_args(name, outdir, seed=None, **scratch):
    """The arguments of ``python -m pplc <name>`` for its rule, as a params function.

    Every file the stage reads comes from the rule's ``input:`` (required ones
    positional, optional ones and lists as ``--name``), in the order the stage declares
    them; ``scratch`` folders (a resume cache, a checkpoint) are handed in the
    same way but are not outputs, since Snakemake deletes a job's outputs
    before it reruns it. The parameters are the stage's keys of the config
    (wildcards fill those the config does not hold), as one ``--params`` JSON.
    The MLflow config hash travels through <results>/.mlflow (written by
    onstart), not as a param: a param would make every config change rerun
    every rule.
    """
    stage = stages.get(name)

    def args(wildcards, input, threads):
        wc = dict(wildcards.items())
        words = []
        options = []
        for key, spec in stage.inputs.items():
            if spec.scratch:
                if key in scratch:
                    options += [f"--{key}", out(scratch[key].format(**wc))]
                continue
            if key not in input.keys():
                if not spec.optional:
                    raise WorkflowError(f"rule for stage {name} lacks input '{key}'")
                continue
            paths = list(input[key]) if spec.many else [input[key]]
            if spec.optional or spec.many:
                options += [f"--{key}", *paths]
            else:
                words += paths
        params = json.dumps(job_params(config, name, **wc), sort_keys=True)
        tag = ",".join(f"{k}={v}" for k, v in wc.items())
        words += [out(outdir.format(**wc)), *options]
        words += [
            "--seed",
            str(config["seed"] if seed is None else seed),
            "--threads",
            str(threads),
        ]
        words += ["--params", params, "--track", RESULTS, "--experiment", EXPERIMENT]
        words += ["--rule", name.replace("-", "_"), "--wildcards", tag]
        return " ".join(shlex.quote(str(w)) for w in words)

    return args


def ingest_inputs(wildcards):
    """The embedded dredger's logs and channel table, or the user's file (and table, if given)."""
    if USE_PLANT:
        return {"logs": out("raw/logs.parquet"), "channels": out("raw/channels.csv")}
    inputs = {"logs": config["data"]["path"]}
    if config["data"].get("channels"):
        inputs["channels"] = config["data"]["channels"]
    return inputs


def agent_inputs(wildcards):
    """The learned world's files, and the logged transitions where a share of each batch is real data."""
    inputs = {
        "codes": out("sdae/codes.parquet"),
        "sdae": out("sdae/model.pt"),
        "dynamics": out("dynamics/improved/model.pt"),
        "reward": out("reward/spec.json"),
        "channels": out("clean/channels.csv"),
    }
    if config["agents"].get("real_share", 0) > 0:
        inputs["transitions"] = out("offline/dataset/transitions.npz")
    return inputs


def all_targets():
    targets = [
        out("clean/report.json"),
        out("screen/fig10.png"),
        out("sdae/metrics.json"),
        out("som/contributions.csv"),
        out("reward/spec.json"),
        out("dynamics/fig11.png"),
        out("agents/fig12.png"),
        out("report/report.md"),
    ]
    if USE_PLANT:
        targets += [out("raw/fig9.png")]
    return targets


onstart:
    shell(
        f"{PY} -m pplc track start --results {shlex.quote(RESULTS)} "
        f"--experiment {shlex.quote(EXPERIMENT)} --config-hash {CONFIG_HASH}"
    )


onsuccess:
    shell(f"{PY} -m pplc track end --results {shlex.quote(RESULTS)}")


onerror:
    shell(f"{PY} -m pplc track fail --results {shlex.quote(RESULTS)}")
