"""make figures: the evaluation of bucketd (docs/evaluation.md).

decode: candump logs through the DBC; metrics: outputs against the
truth; runner: the generator and the real binary; experiments: what is
run; table and plots: what is written. Entry point: python -m figures
(tools/figures.sh).
"""
