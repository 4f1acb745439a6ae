# Learning control (source §4.4): TD3 and DDPG against the learned dredger, then Fig. 12.


rule agent:
    input:
        unpack(agent_inputs),
    output:
        policies=expand(out("agents/{{algo}}/seed{seed}/policy.pt"), seed=SEEDS),
        curves=expand(out("agents/{{algo}}/seed{seed}/curve.csv"), seed=SEEDS),
        metrics=expand(out("agents/{{algo}}/seed{seed}/metrics.json"), seed=SEEDS),
    log:
        out("logs/agent_{algo}.log"),
    benchmark:
        out("benchmarks/agent_{algo}.tsv")
    wildcard_constraints:
        algo="td3|ddpg",
    priority: lambda wildcards: PRIORITY.get(wildcards.algo, 0)
    threads: config["agents"]["threads"]
    resources:
        mem_mb=1500,
        runtime=180,
    params:
        py=PY,
        cli=stage_args("agent", "agents/{algo}", checkpoint="cache/agents/{algo}"),
    shell:
        "{params.py} -m pplc agent {params.cli} 2> {log}"


rule agents_compare:
    input:
        codes=out("sdae/codes.parquet"),
        sdae=out("sdae/model.pt"),
        dynamics=out("dynamics/improved/model.pt"),
        reward=out("reward/spec.json"),
        channels=out("clean/channels.csv"),
        metrics=expand(
            out("agents/{algo}/seed{seed}/metrics.json"), algo=ALGOS, seed=SEEDS
        ),
        curves=expand(out("agents/{algo}/seed{seed}/curve.csv"), algo=ALGOS, seed=SEEDS),
    output:
        operator=out("agents/operator.json"),
        summary=out("agents/summary.csv"),
        fig12=report(
            out("agents/fig12.png"), category="5 Agents", caption="../report/fig12.rst"
        ),
    log:
        out("logs/agents_compare.log"),
    benchmark:
        out("benchmarks/agents_compare.tsv")
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        py=PY,
        cli=stage_args("agents-compare", "agents"),
    shell:
        "{params.py} -m pplc agents-compare {params.cli} 2> {log}"
