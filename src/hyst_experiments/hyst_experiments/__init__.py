"""Experiments on the bench: scenarios, the experiment runner, the batch path, run summaries and the analysis of bags (hyst_experiment, hyst_analyze)."""
