# beamsense: one image for the API (the default command), the Dask scheduler and the Dask workers.
#
#   docker build -t beamsense .
#   docker compose up --build --scale worker=4        # see docker-compose.yml and the README
#
# Everything is installed and the planner's caches are built here, at build time: a container
# downloads nothing when it starts, and workers start warm.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    BEAMSENSE_CACHE_DIR=/opt/beamsense/cache

RUN groupadd --system --gid 10001 beamsense \
 && useradd --system --uid 10001 --gid beamsense --create-home --home-dir /home/beamsense \
            --shell /usr/sbin/nologin beamsense

WORKDIR /opt/beamsense

# The dependency ranges of pyproject.toml, in their own layer (rebuilt only when they change).
COPY pyproject.toml ./
RUN python -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))" > /tmp/requirements.txt \
 && pip install -r /tmp/requirements.txt \
 && rm /tmp/requirements.txt

# The package itself. app.serve runs from this directory, where alembic.ini, migrations/ and
# frontend_static/ lie beside app/ (app/migrate.py finds them relative to the app package);
# `dask worker` imports the same code from site-packages.
COPY . .
RUN pip install --no-deps . \
 && mkdir -p var cache \
 && chown beamsense:beamsense var cache

USER beamsense

# Build the k-independent geometry grid and the critical stiffness of the default geometry on
# both costs (about 20 s) into $BEAMSENSE_CACHE_DIR, so the first force_feedback run and
# /api/landscape need not (and matplotlib's font cache, for the sweep plots). Built as the
# runtime user: the cache files are written with mode 0600.
RUN python -c "from sim.warmup import warm_caches; print(warm_caches()); import matplotlib.pyplot"

# 8000 API, 8080 3D viewer, 8786 Dask scheduler. The API binds BEAMSENSE_HOST (127.0.0.1 unless
# set): to reach it from outside the container set BEAMSENSE_HOST=0.0.0.0, which the settings
# refuse without BEAMSENSE_API_TOKEN (>= 16 characters).
EXPOSE 8000 8080 8786

# ./var holds the SQLite database (sqlite:///./var/beamsense.db): mount a volume there.
VOLUME ["/opt/beamsense/var"]

CMD ["python", "-m", "app.serve"]
