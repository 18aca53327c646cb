"""Across runs: per-job JSON files, representatives, tables, statistics and separation tests."""
