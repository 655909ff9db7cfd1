$schema: "https://json-schema.org/draft/2020-12/schema"
title: VisRSSI collector settings
description: >
  The `visrssi collect` service's own settings (not the pipeline's config.yaml). Unknown keys are
  rejected, and missing keys take the default given here. See docs/collector.md.
type: object
additionalProperties: false
required: [gateways]
$defs:
  mac: {type: string, pattern: "^[0-9A-F]{12}$", description: "upper-case hex, no separators"}
properties:
  raw_dir:
    description: Folder holding the raw-data contract (docs/data-format.md); sessions go in its sessions/ folder.
    type: string
    default: data/raw
  session:
    description: Session id (folder name). null names it after the start time, e.g. 20261213T014700Z. An existing session is continued.
    type: [string, "null"]
    pattern: "^[A-Za-z0-9][A-Za-z0-9_-]*$"
    default: null
  notes: {type: string, default: "", description: "Free text stored in session.json"}
  listen:
    type: object
    default: {}
    additionalProperties: false
    properties:
      host: {type: string, default: 127.0.0.1, description: "Loopback by default; set the robot's LAN address to accept gateways"}
      port: {type: integer, minimum: 0, maximum: 65535, default: 8080, description: "0 picks a free port (printed at start)"}
  site:
    description: >
      What site.json holds besides the gateways. Needed only when site.json does not exist yet;
      when it does, the keys given here (and the gateways) must match it.
    type: object
    additionalProperties: false
    properties:
      site: {type: string, minLength: 1}
      beacons:
        type: array
        items:
          type: object
          additionalProperties: false
          required: [mac, role]
          properties:
            mac: {$ref: "#/$defs/mac"}
            role: {enum: [target, static]}
      camera:
        type: object
        additionalProperties: false
        required: [model, width, height, params]
        properties:
          model: {type: string}
          width: {type: integer, minimum: 1}
          height: {type: integer, minimum: 1}
          params: {type: array, items: {type: number}}
  gateways:
    description: In feature column order. Each gateway posts to /ingest/<token>.
    type: array
    minItems: 1
    items:
      type: object
      additionalProperties: false
      required: [mac, name, token]
      properties:
        mac: {$ref: "#/$defs/mac"}
        name: {type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9_-]*$"}
        token: {type: string, pattern: "^[A-Za-z0-9_-]{16,128}$", description: "A secret of at least 16 URL-safe characters, e.g. `python -c 'import secrets; print(secrets.token_urlsafe(24))'`"}
        position: {type: array, items: {type: number}, minItems: 3, maxItems: 3, description: "x, y, z in metres (optional)"}
  limits:
    type: object
    default: {}
    additionalProperties: false
    properties:
      max_body_bytes: {type: integer, minimum: 1, default: 1048576, description: "Larger bodies get 413"}
      rate_per_s: {type: number, exclusiveMinimum: 0, default: 5, description: "Sustained POSTs per second per gateway; more get 429"}
      burst: {type: integer, minimum: 1, default: 10, description: "POSTs a gateway may send at once above the sustained rate"}
  camera:
    type: object
    default: {}
    additionalProperties: false
    properties:
      backend: {enum: [opencv, realsense, twin], default: opencv}
      mode:
        enum: [latest, per_payload]
        default: latest
        description: "latest: a payload takes the newest frame, reusing it when the camera is slower; per_payload: each payload waits for a fresh frame"
      jpeg_quality: {type: integer, minimum: 1, maximum: 100, default: 90}
      first_frame_timeout_s: {type: number, exclusiveMinimum: 0, default: 5, description: "How long a payload waits for a camera that has not delivered a frame yet"}
      max_frame_age_s: {type: number, exclusiveMinimum: 0, default: 2, description: "latest mode: an older frame (a stalled camera) is not paired; the payload is stored with image null"}
      opencv:
        type: object
        default: {}
        additionalProperties: false
        properties:
          device: {type: [integer, string], default: 0, description: "Index (/dev/videoN) or a device path / stream URL"}
          width: {type: integer, minimum: 1, default: 640}
          height: {type: integer, minimum: 1, default: 480}
          fps: {type: number, exclusiveMinimum: 0, default: 30}
      realsense:
        type: object
        default: {}
        additionalProperties: false
        properties:
          serial: {type: [string, "null"], default: null, description: "Pick one camera when several are plugged in"}
          width: {type: integer, minimum: 1, default: 640}
          height: {type: integer, minimum: 1, default: 480}
          fps: {type: integer, minimum: 1, default: 30}
      twin:
        type: object
        default: {}
        additionalProperties: false
        properties:
          raw_dir: {type: string, default: data/raw, description: "Raw folder of the twin (or recorded) session whose images are played back"}
          session: {type: string, default: s01}
          speed: {type: number, exclusiveMinimum: 0, default: 1, description: "Session seconds per wall-clock second (match the replay's speed)"}
  session_json_every_s:
    type: number
    exclusiveMinimum: 0
    default: 10
    description: How often session.json's end_time is brought up to date while running
