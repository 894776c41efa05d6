# HERDLAB_TOKEN=... docker compose -f docker/compose.yaml up --build
services:
  herdlab:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    environment:
      HERDLAB_TOKEN: ${HERDLAB_TOKEN:?set HERDLAB_TOKEN: POST and DELETE requests need it}
    ports:
      - "8080:8080"
    volumes:
      - herdlab-data:/var/lib/herdlab/data
    restart: unless-stopped
volumes:
  herdlab-data:
