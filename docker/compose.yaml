# Kinefit and its data volume. The token comes from the environment (the shell or a .env file
# beside this one); without it compose refuses to start, as the app would refuse to listen
# beyond loopback. KINEFIT_PRIVATE=1 also closes reads and the live view (the 3D avatar,
# which has no login of its own, is then only served inside the container).
#   KINEFIT_TOKEN=$(openssl rand -hex 24) docker compose -f docker/compose.yaml up --build
name: kinefit
services:
  kinefit:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: kinefit:0.1.0
    init: true
    restart: unless-stopped
    environment:
      KINEFIT_TOKEN: ${KINEFIT_TOKEN:?set KINEFIT_TOKEN (16 characters or more)}
      KINEFIT_PRIVATE: ${KINEFIT_PRIVATE:-0}
    ports:
      - "${KINEFIT_PORT:-8000}:8000"
      - "${KINEFIT_VISER_PORT:-8081}:8081"
    volumes:
      - kinefit-data:/data
    # a RealSense camera for `--source realsense` (set in the page's source picker or the
    # command): pass its USB bus in
    # devices:
    #   - /dev/bus/usb:/dev/bus/usb

volumes:
  kinefit-data:
