"""Experiments: definitions (config/experiments/*.yaml), the runner, statistics and reports."""
