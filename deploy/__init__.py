"""Deployment assets (zenoh configs, containers, Kubernetes) and the local topology tools.

Containers run zenohd from the official eclipse/zenoh image. `python -m fuzzygrasp.deploy.router`
is its stand-in for local runs and tests (PyPI ships no zenohd); `grasp-scale-bench` measures
throughput against 1, 2 and 3 replicas behind it.
"""
