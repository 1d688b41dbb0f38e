"""beamsense web service: settings, routes, schemas, the job queue and its executors, the 3D
viewer (docs/architecture.md)."""
