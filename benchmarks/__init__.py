"""Accuracy and speed benchmarks (``make bench``); results in benchmarks/results/."""
