import json
import shlex
import sys

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version

from pplc.config import config_hash, validate_config
from pplc.io import UserInputError

min_version("9.0")


# The schema (workflow/schemas/config.schema.yaml) fills in defaults and rejects
# unknown keys; the message names the offending key.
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


def out(path):
    """A path under the results root."""
    return f"{RESULTS}/{path}"


def as_json(obj):
    """A shell-quoted JSON argument (parameters travel to the CLI this way)."""
    return shlex.quote(json.dumps(obj, sort_keys=True))


def track(rule, wildcards=None):
    """CLI options that make a job log itself as a child MLflow run."""
    wc = ",".join(f"{k}={v}" for k, v in (wildcards or {}).items())
    # The config hash travels through <results>/.mlflow (written by onstart), not
    # as a param: a param would make every config change rerun every rule.
    return (
        f"--track {shlex.quote(RESULTS)} --experiment {shlex.quote(EXPERIMENT)} "
        f"--rule {rule} --wildcards {shlex.quote(wc)}"
    )


def all_targets():
    targets = [
        out("clean/report.json"),
        out("screen/fig10.png"),
        out("sdae/metrics.json"),
        out("som/contributions.csv"),
        out("reward/spec.json"),
        out("dynamics/fig11.png"),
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
