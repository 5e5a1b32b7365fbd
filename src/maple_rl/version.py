"""The package version (`maple_rl.__version__`), recorded in each run's config.json."""

__version__ = "0.1.0"
