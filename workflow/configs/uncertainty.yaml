# The agents trained with MOPO's uncertainty penalty (beyond the source): the learned reward
# minus lambda times the ensemble's spread, so a policy pays for leaving the states the logs
# cover. Evaluated like the default run, under its own results root:
#   snakemake --cores 2 --configfile config.yaml workflow/configs/uncertainty.yaml
# docs/evaluation.md ("The uncertainty option") compares the two on the plant.
results: results/uncertainty
experiment: pplc-uncertainty
agents:
  algos: [td3]  # the comparison of interest: TD3 with and without the penalty
  uncertainty_penalty: 1.0
