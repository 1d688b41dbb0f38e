"""Executors feed queued jobs to simulate(): local worker processes or a Dask cluster
(docs/queue.md, docs/deployment.md)."""
