# Offline RL baselines (docs/offline.md): the logged transitions as a Minari dataset, and
# d3rlpy's TD3+BC and IQL trained on them alone, never on the learned model or the plant.


rule offline_dataset:
    input:
        logs=out("clean/logs.parquet"),
        codes=out("sdae/codes.parquet"),
        reward=out("reward/spec.json"),
        channels=out("clean/channels.csv"),
    output:
        transitions=out("offline/dataset/transitions.npz"),
        minari=directory(out("offline/dataset/minari")),
        summary=out("offline/dataset/summary.json"),
    log:
        out("logs/offline_dataset.log"),
    benchmark:
        out("benchmarks/offline_dataset.tsv")
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        py=PY,
        cli=stage_args("offline-dataset", "offline/dataset"),
    shell:
        "{params.py} -m pplc offline-dataset {params.cli} 2> {log}"


rule offline_agent:
    input:
        transitions=out("offline/dataset/transitions.npz"),
    output:
        policies=expand(
            out("offline/{{algo}}/seed{seed}/policy.pt"), seed=OFFLINE_SEEDS
        ),
        curves=expand(out("offline/{{algo}}/seed{seed}/curve.csv"), seed=OFFLINE_SEEDS),
        metrics=expand(
            out("offline/{{algo}}/seed{seed}/metrics.json"), seed=OFFLINE_SEEDS
        ),
    log:
        out("logs/offline_agent_{algo}.log"),
    benchmark:
        out("benchmarks/offline_agent_{algo}.tsv")
    wildcard_constraints:
        algo="td3bc|iql",
    threads: config["offline"]["threads"]
    resources:
        mem_mb=1000,
        runtime=30,
    params:
        py=PY,
        cli=stage_args("offline-agent", "offline/{algo}"),
    shell:
        "{params.py} -m pplc offline-agent {params.cli} 2> {log}"
