# A scenario file: `hlwnet scenario show config/paper_strict.yaml`, `--scenario FILE`.
# Any Scenario field (see `hlwnet scenario show ji2024`) on top of a base preset; here every
# choice where the paper's text departs from the authors' code (README, MODEL.md section 9).
base: paper
name: paper_strict
step_s: 0.001          # the paper's Alg. 1 time step, seconds (code: 0.01)
allocation: pf         # proportional fairness, as the paper words it (code: equal share)
