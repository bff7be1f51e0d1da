"""Deployment assets (zenoh configs, containers, Kubernetes) and the local topology tools.

`python -m deploy.router` runs a Zenoh router from the Python bindings (no zenohd binary ships on
PyPI); `python -m deploy.scale_bench` measures throughput against 1, 2 and 3 replicas behind it.
"""
