# The default twin world: a 16 x 10 m open-plan office, 3 m high, modelled on the original site.
# Pure data, read by visrssi.twin.world. Coordinates are metres; x east, y north, z up, origin at
# the south-west floor corner. Every box is axis-aligned: a floor footprint `min`/`max` [x, y] and
# a height range `z`. Materials give each surface its look and, for walls, their radio class
# (light or heavy, COST-231 multi-wall). Yaw is in degrees, counter-clockwise from +x.
name: office-160m2
size: [16.0, 10.0, 3.0]            # width (x), depth (y), height (z)

materials:
  # texture: base colour (RGB 0-255), smooth noise amplitude and scale, fine grain, decorations
  # per square metre (shapes, text), and an optional tile grid. `wall` is the radio class.
  painted_concrete: {wall: heavy, base: [178, 172, 160], noise: 0.10, noise_scale_m: 0.6, grain: 0.10, shapes_per_m2: 8.0, text_per_m2: 3.0}
  poster_wall:      {wall: heavy, base: [196, 190, 176], noise: 0.08, noise_scale_m: 0.4, grain: 0.10, shapes_per_m2: 16.0, text_per_m2: 6.0}
  plaster:          {wall: light, base: [214, 210, 200], noise: 0.03, noise_scale_m: 1.0, grain: 0.03, shapes_per_m2: 2.0, text_per_m2: 1.0}
  pinboard:         {wall: light, base: [150, 120, 90],  noise: 0.12, noise_scale_m: 0.2, grain: 0.12, shapes_per_m2: 14.0, text_per_m2: 8.0}
  concrete:         {wall: heavy, base: [150, 150, 146], noise: 0.14, noise_scale_m: 0.3, grain: 0.12, shapes_per_m2: 1.0, text_per_m2: 0.3}
  wood:             {wall: none,  base: [150, 105, 66],  noise: 0.15, noise_scale_m: 0.15, grain: 0.08, shapes_per_m2: 3.0, text_per_m2: 1.0}
  metal:            {wall: none,  base: [120, 128, 136], noise: 0.03, noise_scale_m: 0.8, grain: 0.02, shapes_per_m2: 1.5, text_per_m2: 0.5}
  fabric:           {wall: none,  base: [70, 90, 120],   noise: 0.10, noise_scale_m: 0.1, grain: 0.10, shapes_per_m2: 0.5, text_per_m2: 0.0}
  carpet:           {wall: none,  base: [96, 100, 112],  noise: 0.22, noise_scale_m: 0.25, grain: 0.16, shapes_per_m2: 2.0, text_per_m2: 0.2}
  ceiling_tile:     {wall: none,  base: [226, 226, 222], noise: 0.03, noise_scale_m: 0.8, grain: 0.02, shapes_per_m2: 0.3, text_per_m2: 0.0, tile_m: 0.6, lights_per_m2: 0.08}

floor: carpet
ceiling: ceiling_tile

boxes:
  # outer walls (0.2 m thick, outside the room), split so each stretch has its own look
  - {name: south-a, min: [-0.2, -0.2], max: [6.0, 0.0],   z: [0, 3], material: poster_wall}
  - {name: south-b, min: [6.0, -0.2],  max: [11.0, 0.0],  z: [0, 3], material: painted_concrete}
  - {name: south-c, min: [11.0, -0.2], max: [16.2, 0.0],  z: [0, 3], material: poster_wall}
  - {name: east-a,  min: [16.0, -0.2], max: [16.2, 5.0],  z: [0, 3], material: painted_concrete}
  - {name: east-b,  min: [16.0, 5.0],  max: [16.2, 10.2], z: [0, 3], material: poster_wall}
  - {name: north-a, min: [-0.2, 10.0], max: [5.0, 10.2],  z: [0, 3], material: painted_concrete}
  - {name: north-b, min: [5.0, 10.0],  max: [11.0, 10.2], z: [0, 3], material: poster_wall}
  - {name: north-c, min: [11.0, 10.0], max: [16.2, 10.2], z: [0, 3], material: painted_concrete}
  - {name: west-a,  min: [-0.2, -0.2], max: [0.0, 5.0],   z: [0, 3], material: poster_wall}
  - {name: west-b,  min: [-0.2, 5.0],  max: [0.0, 10.2],  z: [0, 3], material: painted_concrete}
  # interior partitions: a meeting room (north-west) and an office room (south-east)
  - {name: meeting-south, min: [0.0, 6.45],  max: [3.4, 6.55],  z: [0, 3], material: pinboard}
  - {name: meeting-east,  min: [4.95, 6.5],  max: [5.05, 10.0], z: [0, 3], material: pinboard}
  - {name: office-west,   min: [10.95, 0.0], max: [11.05, 2.4], z: [0, 3], material: plaster}
  - {name: office-north,  min: [11.0, 3.95], max: [16.0, 4.05], z: [0, 3], material: pinboard}
  # a concrete service core and three pillars
  - {name: core,     min: [7.5, 8.2],   max: [9.0, 10.0],  z: [0, 3], material: concrete}
  - {name: pillar-1, min: [5.3, 2.8],   max: [5.7, 3.2],   z: [0, 3], material: concrete}
  - {name: pillar-2, min: [8.3, 4.8],   max: [8.7, 5.2],   z: [0, 3], material: concrete}
  - {name: pillar-3, min: [12.8, 6.6],  max: [13.2, 7.0],  z: [0, 3], material: concrete}
  # furniture
  - {name: desk-1,        min: [1.2, 1.3],   max: [2.8, 2.1],   z: [0, 0.75], material: wood}
  - {name: desk-2,        min: [1.2, 3.8],   max: [2.8, 4.6],   z: [0, 0.75], material: wood}
  - {name: desk-3,        min: [6.8, 1.3],   max: [8.4, 2.1],   z: [0, 0.75], material: wood}
  - {name: desk-4,        min: [12.4, 1.4],  max: [14.0, 2.2],  z: [0, 0.75], material: wood}
  - {name: meeting-table, min: [1.2, 7.9],   max: [3.4, 8.9],   z: [0, 0.75], material: wood}
  - {name: cabinet-west,  min: [0.0, 5.0],   max: [0.5, 6.0],   z: [0, 1.9],  material: metal}
  - {name: cabinet-east,  min: [15.5, 4.6],  max: [16.0, 5.6],  z: [0, 1.9],  material: metal}
  - {name: shelf,         min: [9.6, 9.55],  max: [11.0, 10.0], z: [0, 1.2],  material: wood}
  - {name: printer,       min: [9.7, 0.0],   max: [10.5, 0.6],  z: [0, 1.0],  material: metal}
  - {name: sofa,          min: [13.2, 9.15], max: [15.4, 10.0], z: [0, 0.8],  material: fabric}

# BLE gateways (Minew G1) on the walls at about 2.5 m. The order is the feature column order.
gateways:
  - {name: gw1, mac: AC233FC001EA, position: [0.05, 2.5, 2.5]}
  - {name: gw2, mac: AC233FC001EB, position: [6.5, 0.05, 2.45]}
  - {name: gw3, mac: AC233FC001EC, position: [15.95, 2.0, 2.55]}
  - {name: gw4, mac: AC233FC001ED, position: [12.0, 9.95, 2.5]}
  - {name: gw5, mac: AC233FC001EE, position: [2.5, 9.95, 2.5]}

# Beacons. Targets ride on the robot: `offset` [forward, left, up] metres from the camera centre's
# floor point, and `facing_deg` is where the antenna's main lobe points relative to the robot's
# heading. Static beacons are fixed in the site; `ibeacon: false` ones send non-iBeacon adverts.
beacons:
  - {mac: AC233FA03208, role: target, advertising_interval_ms: 100, offset: [0.10, 0.0, 0.9],   facing_deg: 0,    minor: 1}
  - {mac: AC233FA03209, role: target, advertising_interval_ms: 200, offset: [-0.05, 0.09, 0.9], facing_deg: 120,  minor: 2}
  - {mac: AC233FA0320A, role: target, advertising_interval_ms: 350, offset: [-0.05, -0.09, 0.9],facing_deg: -120, minor: 3}
  - {mac: AC233FA018E3, role: static, advertising_interval_ms: 500,  position: [3.0, 0.05, 1.5],  ibeacon: true,  minor: 11}
  - {mac: AC233FA018E4, role: static, advertising_interval_ms: 1000, position: [8.0, 5.25, 1.2], ibeacon: false}
  - {mac: AC233FA018E5, role: static, advertising_interval_ms: 700,  position: [13.0, 3.9, 1.8], ibeacon: true,  minor: 13}
  - {mac: AC233FA018E6, role: static, advertising_interval_ms: 1000, position: [2.0, 8.4, 0.8],  ibeacon: false}
  - {mac: AC233FA018E7, role: static, advertising_interval_ms: 500,  position: [15.9, 8.0, 1.5], ibeacon: true,  minor: 15}
  - {mac: AC233FA018E8, role: static, advertising_interval_ms: 850,  position: [10.2, 9.7, 1.3], ibeacon: false}
  - {mac: AC233FA018E9, role: static, advertising_interval_ms: 1000, position: [7.6, 1.7, 0.8],  ibeacon: true,  minor: 19}

# Phones and other devices that gateways also hear; they are not in site.json.
foreign_devices: 2

# The robot camera sits on the robot's centre at this height, looking along its heading.
camera_height_m: 1.2

# Surveyed reference camera poses [x, y, z, yaw_deg], spread over the site, each looking at parts
# the robot sees.
reference_poses:
  - [1.0, 0.7, 1.25, 20]
  - [4.2, 5.4, 1.3, -30]
  - [9.8, 6.2, 1.25, 200]
  - [15.0, 7.0, 1.3, 160]
  - [2.2, 7.2, 1.25, 60]
  - [14.8, 3.0, 1.3, 175]
  - [9.5, 3.2, 1.25, 95]
  - [6.5, 7.4, 1.3, -100]

# Interference: a nearby radio station adds noise and packet loss near the east wall.
interference:
  center: [15.0, 8.0]
  radius_m: 2.5
