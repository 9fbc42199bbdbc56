"""Benchmarks: synthetic inputs, time and peak memory per stage."""
