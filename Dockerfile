# One image for every service of docker-compose.yml (router, world, AUVs).
# Docker is optional: `swarm launch` runs the same swarm on one machine without it.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /app

# Dependencies first, so code edits do not reinstall numpy/scipy/zenoh/rerun.
# rerun-sdk is pinned: swarm/viz/rerun_view.py uses the 0.41 API (set_time, Scalars,
# serve_grpc).
COPY pyproject.toml README.md ./
RUN python -c "import tomllib; d = tomllib.load(open('pyproject.toml', 'rb')); \
print('\n'.join(d['project']['dependencies']))" > /tmp/requirements.txt \
 && pip install -r /tmp/requirements.txt "rerun-sdk==0.41.0" \
 && rm /tmp/requirements.txt

COPY world ./world
COPY agents ./agents
COPY swarm ./swarm
COPY configs ./configs
RUN pip install --no-deps . \
 && useradd --create-home --uid 10001 swarm \
 && mkdir -p /app/recordings && chown swarm /app/recordings

USER swarm
# 7447: Zenoh router; 7448: Zenoh node listeners; 9876: Rerun gRPC and 9090: Rerun web
# viewer (world, --rerun web).
EXPOSE 7447 7448 9876 9090
ENTRYPOINT ["swarm"]
CMD ["--help"]
