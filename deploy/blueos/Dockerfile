# north-finder as a BlueOS extension (docs/deploy.md "BlueOS extension"). Build from the repository root, one
# image for every Pi BlueOS runs on (32-bit userland: linux/arm/v7; 64-bit: linux/arm64) and desktop BlueOS:
#   docker buildx build --platform linux/arm/v7,linux/arm64,linux/amd64 -f deploy/blueos/Dockerfile \
#     --build-arg README_URL=https://raw.githubusercontent.com/YOU/north-finder/{tag}/README.md \
#     --build-arg PROJECT_URL=https://github.com/YOU/north-finder --build-arg CONTACT_EMAIL=you@example.org \
#     -t YOU/blueos-north-finder:0.1.0 --push .
# Why Debian trixie for all three (docs/deploy.md "Image, per architecture", measured): PyPI has no armv7
# wheel of numpy, scipy, pyyaml or spidev, and bookworm's python3-numpy 1.24 / python3-scipy 1.10 are older
# than our pins; trixie's python3-numpy 2.2.4 and python3-scipy 1.15.3 meet them on armhf, arm64 and amd64
# alike, so nothing is compiled and every architecture runs the same packages (Python 3.13).
# The LABELs are what BlueOS's extension manager (kraken) and the extensions repository read: version,
# permissions (the Docker create-config JSON: host networking, the rig's devices, the data folder), authors,
# company, readme, links, type, tags, requirements. tests/service/web/test_web_blueos.py parses them as JSON.

FROM debian:trixie-slim AS build
RUN apt-get update && apt-get install -y --no-install-recommends python3 python3-venv && rm -rf /var/lib/apt/lists/*
COPY . /src
# The wheel of north-finder alone (pure Python; hatchling is fetched into pip's build environment).
RUN python3 -m venv /build && /build/bin/pip wheel --no-cache-dir --no-deps --wheel-dir /wheels /src

FROM debian:trixie-slim
# Debian's compiled packages (numpy, scipy, yaml, aiohttp, lxml, spidev, gpiod): none of them is built here.
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3 python3-venv python3-numpy python3-scipy python3-yaml python3-serial python3-aiohttp \
        python3-lxml python3-spidev python3-smbus2 python3-libgpiod \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /wheels /wheels
# A venv that sees Debian's packages: pip adds only what Debian lacks (pymavlink and fastcrc, from PyPI);
# --prefer-binary: on armv7 the newest pymavlink is a source release, 2.4.43 a pure-Python wheel.
RUN python3 -m venv --system-site-packages /opt/north-finder \
    && /opt/north-finder/bin/pip install --no-cache-dir --prefer-binary --find-links /wheels 'north-finder[pi]' \
    && rm -rf /wheels \
    && ln -s "$(/opt/north-finder/bin/python -c 'from companion.domain.shipped import shipped_config_dir; print(shipped_config_dir())')" /etc/north-finder \
    && test -f /etc/north-finder/blueos.yaml
ENV PATH=/opt/north-finder/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
# NF_WEB_TOKEN: the status page's control token (config/blueos.yaml reads it; unset: a read-only page).
ENV PYTHONUNBUFFERED=1
VOLUME /data

# The status page's snapshot (GET /api/status, config/blueos.yaml's port 8099): 200 while the service's loop
# answers; a non-2xx answer or none in 10 s fails the check (urlopen raises).
HEALTHCHECK --interval=30s --timeout=15s --start-period=60s --retries=3 \
    CMD ["python3", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8099/api/status', timeout=10)"]

LABEL version="0.1.0"
LABEL permissions='{\
  "NetworkMode": "host",\
  "HostConfig": {\
    "NetworkMode": "host",\
    "Binds": ["/usr/blueos/extensions/north-finder:/data"],\
    "Devices": [\
      {"PathOnHost": "/dev/i2c-1", "PathInContainer": "/dev/i2c-1", "CgroupPermissions": "rwm"},\
      {"PathOnHost": "/dev/spidev0.0", "PathInContainer": "/dev/spidev0.0", "CgroupPermissions": "rwm"},\
      {"PathOnHost": "/dev/gpiochip0", "PathInContainer": "/dev/gpiochip0", "CgroupPermissions": "rwm"}\
    ]\
  }\
}'
# The publisher's project page and contact. The defaults are placeholders (the project has no public page or
# address yet): replace them with --build-arg when publishing (docs/deploy.md).
ARG PROJECT_URL="https://github.com/north-finder/north-finder"
ARG CONTACT_EMAIL="north-finder@users.noreply.github.com"
# Double quotes: Docker expands ${...} there, never inside single quotes.
LABEL authors="[{\"name\": \"north-finder developers\", \"email\": \"${CONTACT_EMAIL}\"}]"
LABEL company="{\"name\": \"north-finder\", \"about\": \"True north from MEMS gyros on a turntable, for ArduSub\", \"email\": \"${CONTACT_EMAIL}\"}"
LABEL links="{\"website\": \"${PROJECT_URL}\", \"support\": \"${PROJECT_URL}/issues\", \"docs\": \"${PROJECT_URL}/blob/main/docs/deploy.md\", \"source\": \"${PROJECT_URL}\"}"
# Where the extensions repository fetches the README (text/plain; it puts the image's tag in {tag}).
ARG README_URL="https://raw.githubusercontent.com/north-finder/north-finder/{tag}/README.md"
LABEL readme="${README_URL}"
LABEL type="device-integration"
LABEL tags='["navigation", "heading", "gyrocompass", "mavlink"]'
LABEL requirements="core >= 1.1"

# The shipped BlueOS config inside the installed wheel (companion/_shipped/config/blueos.yaml, linked above).
CMD ["north-finder", "--log-level", "info", "run", "--config", "/etc/north-finder/blueos.yaml"]
