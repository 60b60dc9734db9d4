"""Closed-loop runs, metrics and the paper's experiments."""
