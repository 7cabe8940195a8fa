"""Command-line tools: SRB simulator, benchmarks, trajectory optimization, demo."""
