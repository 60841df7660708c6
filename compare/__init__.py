"""The only package that knows both the reference (pinmodel) and the explicit models:
term registry, comparison engine, studies, claims, reports, datasets and the CLI."""
