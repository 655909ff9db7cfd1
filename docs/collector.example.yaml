# Settings for `visrssi collect` (validated against src/visrssi/collector/settings.schema.yaml).
# Keep this file private (chmod 600): it holds the gateway tokens.
raw_dir: data/raw
session: null            # null: named after the start time, e.g. 20261213T014700Z
notes: "robot walk, office A"

listen:
  host: 127.0.0.1        # loopback only; put the robot's LAN address here so gateways can reach it
  port: 8080

# Written to data/raw/site.json the first time; checked against it afterwards.
site:
  site: office-a
  beacons:
    - {mac: AC233FA03208, role: target}
    - {mac: AC233FA018E3, role: static}
  # camera: {model: PINHOLE, width: 640, height: 480, params: [502.3, 502.3, 320, 240]}

# In feature column order. Each gateway posts to http://<host>:<port>/ingest/<token>.
gateways:
  - {name: gw1, mac: AC233FC001EA, token: replace-with-a-secret-of-24-characters-1}
  - {name: gw2, mac: AC233FC001EB, token: replace-with-a-secret-of-24-characters-2}
  - {name: gw3, mac: AC233FC001EC, token: replace-with-a-secret-of-24-characters-3}
  - {name: gw4, mac: AC233FC001ED, token: replace-with-a-secret-of-24-characters-4}
  - {name: gw5, mac: AC233FC001EE, token: replace-with-a-secret-of-24-characters-5}

limits:
  max_body_bytes: 1048576  # 413 above
  rate_per_s: 5            # per gateway, sustained; 429 above
  burst: 10

camera:
  backend: opencv          # opencv | realsense | twin
  mode: latest             # latest: reuse the newest frame; per_payload: a fresh frame each
  jpeg_quality: 90
  opencv: {device: 0, width: 640, height: 480, fps: 30}

# Live positions from a trained model (docs/locate.md); null leaves them off.
positions:
  model: null              # e.g. results/models/per_gateway_lstm
  token: null              # what readers send to /positions, its stream and the /live page
  settle_s: 1.5
  track_s: 60

session_json_every_s: 10
