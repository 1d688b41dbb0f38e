"""beamsense web service: settings, routes, schemas, the job queue and its executors."""
