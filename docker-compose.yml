# beamsense on a Dask cluster: one scheduler, N workers, and the API whose dispatcher feeds them
# from the job queue in SQLite (README: "Scaling out with Dask").
#
#   export BEAMSENSE_API_TOKEN=$(python3 -c 'import secrets; print(secrets.token_urlsafe(24))')
#   docker compose up --build --scale worker=4
#
# The API and the 3D viewer are published on 127.0.0.1 only (BEAMSENSE_PUBLISH_ADDR=0.0.0.0 to
# expose them; writes need the bearer token either way). The scheduler port is not published: a
# Dask scheduler runs whatever its clients send, so keep it on a private network.

x-beamsense: &beamsense
  image: beamsense:${BEAMSENSE_IMAGE_TAG:-local}
  build: .
  init: true
  restart: unless-stopped

services:
  scheduler:
    <<: *beamsense
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--no-dashboard"]
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('127.0.0.1', 8786), 2)"]
      interval: 5s
      timeout: 3s
      retries: 12

  worker:
    <<: *beamsense
    # One process with one thread per container: a MuJoCo run is CPU-bound and holds the GIL, so
    # threads would not run in parallel. Scale with `--scale worker=N` (about one per core).
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--nworkers", "1",
              "--no-dashboard"]
    working_dir: /tmp  # MuJoCo writes MUJOCO_LOG.TXT to the working directory
    deploy:
      replicas: 2
    depends_on:
      scheduler:
        condition: service_healthy

  api:
    <<: *beamsense
    command: ["python", "-m", "app.serve"]
    environment:
      BEAMSENSE_EXECUTOR: dask
      BEAMSENSE_DASK_SCHEDULER: tcp://scheduler:8786
      BEAMSENSE_HOST: 0.0.0.0  # inside the container; the settings then require a token
      BEAMSENSE_API_TOKEN: ${BEAMSENSE_API_TOKEN:?set BEAMSENSE_API_TOKEN (at least 16 characters)}
      BEAMSENSE_DATABASE_URL: sqlite:///./var/beamsense.db
    ports:
      # the host ports must stay 8000 and 8080: /viewer redirects to the API's host name, port 8080
      - "${BEAMSENSE_PUBLISH_ADDR:-127.0.0.1}:8000:8000"
      - "${BEAMSENSE_PUBLISH_ADDR:-127.0.0.1}:8080:8080"
    volumes:
      - beamsense-var:/opt/beamsense/var  # the SQLite database (one API container only)
    stop_grace_period: 45s  # running jobs are handed back to the queue on SIGTERM
    healthcheck:
      test: ["CMD", "python", "-c", "import httpx; httpx.get('http://127.0.0.1:8000/api/health', timeout=3).raise_for_status()"]
      interval: 10s
      timeout: 5s
      retries: 6
      start_period: 20s
    depends_on:
      scheduler:
        condition: service_healthy

volumes:
  beamsense-var:
