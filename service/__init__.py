"""Campaigns, scenarios, storage, statistics and the CLI."""
