# PPLC: offline learning of a swing-speed controller for cutter suction dredgers.
# `snakemake --cores 2` runs the whole study; see README.md.


configfile: "config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/data.smk"
include: "workflow/rules/preprocess.smk"
include: "workflow/rules/reward.smk"
include: "workflow/rules/dynamics.smk"
include: "workflow/rules/agents.smk"
include: "workflow/rules/offline.smk"
include: "workflow/rules/eval.smk"
include: "workflow/rules/report.smk"


rule all:
    default_target: True
    input:
        all_targets(),
