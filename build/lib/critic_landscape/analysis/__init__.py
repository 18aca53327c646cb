"""Across runs: per-job records, representatives, tables, statistics and separation tests."""
