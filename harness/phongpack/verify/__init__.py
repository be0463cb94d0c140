"""Comparing images: metrics and pictures, check, baselines, regress, compare, reports."""
