$schema: "https://json-schema.org/draft/2020-12/schema"
title: VisRSSI twin world
description: >
  A world file of the synthetic twin (src/visrssi/twin/worlds/<name>.yaml, or any path given as
  twin.world), after twin.world_overrides and a session's twin.changes are applied. Unknown keys are
  rejected and missing optional keys take the default given here. See docs/twin.md.
type: object
additionalProperties: false
required: [name, size, materials, floor, ceiling, boxes, gateways, beacons, camera_height_m, reference_poses, interference]
$defs:
  mac: {type: string, pattern: "^[0-9A-Fa-f]{12}$"}
  xy: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
  xyz: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
properties:
  name: {type: string, minLength: 1}
  size: {$ref: "#/$defs/xyz", description: "width (x), depth (y), height (z) in metres"}
  materials:
    description: Each surface's texture recipe and, for walls, its radio class (COST-231 multi-wall)
    type: object
    additionalProperties:
      type: object
      additionalProperties: false
      required: [base]
      properties:
        wall: {enum: [none, light, heavy], default: none, description: "none: blocks the robot only"}
        base: {type: array, items: {type: number, minimum: 0, maximum: 255}, minItems: 3, maxItems: 3, description: "RGB"}
        noise: {type: number, minimum: 0, default: 0.1, description: "Amplitude of the smooth brightness noise"}
        noise_scale_m: {type: number, exclusiveMinimum: 0, default: 0.5}
        grain: {type: number, minimum: 0, default: 0.0, description: "Per-texel noise"}
        shapes_per_m2: {type: number, minimum: 0, default: 0}
        text_per_m2: {type: number, minimum: 0, default: 0}
        tile_m: {type: number, exclusiveMinimum: 0, description: "Ceiling tiles of this size (none without it)"}
        lights_per_m2: {type: number, minimum: 0, default: 0, description: "Light panels among the tiles"}
  floor: {type: string, description: "A material"}
  ceiling: {type: string, description: "A material"}
  boxes:
    description: Walls, pillars and furniture; the robot's planner avoids them and a radio ray loses its material's wall class through them
    type: array
    items:
      type: object
      additionalProperties: false
      required: [name, min, max, z, material]
      properties:
        name: {type: string}
        min: {$ref: "#/$defs/xy"}
        max: {$ref: "#/$defs/xy"}
        z: {$ref: "#/$defs/xy", description: "bottom and top, metres"}
        material: {type: string}
  gateways:
    type: array
    minItems: 1
    items:
      type: object
      additionalProperties: false
      required: [name, mac, position]
      properties:
        name: {type: string}
        mac: {$ref: "#/$defs/mac"}
        position: {$ref: "#/$defs/xyz"}
        powered: {type: boolean, default: true, description: "false: off for the session (twin.changes gateway_off)"}
  beacons:
    type: array
    items:
      type: object
      additionalProperties: false
      required: [mac, role, advertising_interval_ms]
      properties:
        mac: {$ref: "#/$defs/mac"}
        role: {enum: [target, static], description: "target: on the robot (needs offset); static: fixed (needs position)"}
        advertising_interval_ms: {type: number, exclusiveMinimum: 0}
        ibeacon: {type: boolean, default: true, description: "false: advertises as an unknown device"}
        minor: {type: integer, minimum: 0, default: 0}
        position: {$ref: "#/$defs/xyz"}
        offset: {$ref: "#/$defs/xyz", description: "forward, left, up from the robot's floor point"}
        facing_deg: {type: number, default: 0.0, description: "Antenna main lobe relative to the robot's heading"}
  foreign_devices: {type: integer, minimum: 0, default: 0, description: "Other BLE devices each gateway hears"}
  camera_height_m: {type: number, exclusiveMinimum: 0}
  reference_poses:
    description: "x, y, z, yaw (degrees) of each reference image; at least 3"
    type: array
    items: {type: array, items: {type: number}, minItems: 4, maxItems: 4}
  interference:
    type: object
    additionalProperties: false
    required: [center, radius_m]
    properties:
      center: {$ref: "#/$defs/xy"}
      radius_m: {type: number, minimum: 0}
