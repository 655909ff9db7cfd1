$schema: "https://json-schema.org/draft/2020-12/schema"
title: VisRSSI pipeline configuration
description: >
  Every key the workflow reads. Unknown keys are rejected, and missing keys take the default
  given here. Each section is owned by one stage group; see docs/config.md.
type: object
additionalProperties: false
properties:
  source:
    description: Where the raw data comes from.
    enum: [twin, recorded]
    default: twin
  raw_dir:
    description: Folder holding the raw-data contract (docs/data-format.md).
    type: string
    default: data/raw

  twin:
    type: object
    default: {}
    additionalProperties: false
    properties:
      seed: {type: integer, minimum: 0, default: 7}
      sessions: {type: integer, minimum: 1, maximum: 99, default: 2}
      duration_s: {type: number, exclusiveMinimum: 0, maximum: 86400, default: 150}
      camera_hz: {type: number, exclusiveMinimum: 0, maximum: 30, default: 1.0}
      world: {type: string, default: office-160m2, description: "A bundled world (src/visrssi/twin/worlds/<name>.yaml) or a path to a world YAML file"}
      world_overrides:
        type: object
        default: {}
        description: "Deep-merged into the world description (dicts merge, lists and values replace); see docs/twin.md"
      render: {type: boolean, default: true, description: "false writes payloads and truth only, images/ stays empty (use with poses.source: truth)"}
      camera:
        type: object
        default: {}
        additionalProperties: false
        description: "The robot's level pinhole camera, also used for the reference images"
        properties:
          width: {type: integer, minimum: 64, maximum: 4096, default: 640}
          height: {type: integer, minimum: 48, maximum: 4096, default: 480}
          hfov_deg: {type: number, minimum: 20, maximum: 150, default: 65, description: "Horizontal field of view"}
          texels_per_m: {type: number, minimum: 16, maximum: 512, default: 128, description: "Texture resolution of every surface (mip-mapped)"}
      degrade:
        type: object
        default: {}
        additionalProperties: false
        description: "Camera degradations applied to every rendered frame"
        properties:
          enabled: {type: boolean, default: true}
          exposure_time_s: {type: number, minimum: 0, maximum: 0.2, default: 0.03, description: "Sets the motion blur from turning and driving"}
          vibration_px: {type: number, minimum: 0, maximum: 20, default: 1.5, description: "Largest vertical shake blur, pixels"}
          defocus_px: {type: number, minimum: 0, maximum: 5, default: 0.6, description: "Gaussian blur sigma, pixels"}
          read_noise: {type: number, minimum: 0, maximum: 0.2, default: 0.012, description: "Sensor read-noise sigma (fraction of full scale)"}
          shot_noise: {type: number, minimum: 0, maximum: 0.3, default: 0.04, description: "Photon noise: sigma = shot_noise * sqrt(signal)"}
          exposure_drift_ev: {type: number, minimum: 0, maximum: 2, default: 0.3, description: "Std of the slow exposure drift, EV"}
          exposure_tau_s: {type: number, exclusiveMinimum: 0, default: 40, description: "Correlation time of exposure and white-balance drift"}
          auto_exposure: {type: number, minimum: 0, maximum: 1, default: 0.6, description: "How strongly auto-exposure pulls mean brightness to mid-grey"}
          white_balance_drift: {type: number, minimum: 0, maximum: 0.3, default: 0.04, description: "Std of each channel's white-balance gain drift"}
          vignetting: {type: number, minimum: 0, maximum: 0.9, default: 0.3, description: "Brightness loss in the image corners"}
          radial_k1: {type: number, minimum: -0.5, maximum: 0.5, default: 0.0, description: "Radial distortion (COLMAP SIMPLE_RADIAL k); 0 keeps a PINHOLE camera"}
          jpeg_quality: {type: integer, minimum: 10, maximum: 100, default: 85}
      robot:
        type: object
        default: {}
        additionalProperties: false
        properties:
          walk: {enum: [explore, patrol], default: explore, description: "explore: always head for the least-visited floor cell (uniform cover, no route repeats); patrol: a fixed loop of stops per site, as a survey robot drives (docs/twin.md)"}
          patrol:
            type: object
            default: {}
            additionalProperties: false
            description: "The patrol walk (walk: patrol)"
            properties:
              waypoints: {type: integer, minimum: 2, maximum: 50, default: 6, description: "Stops of the loop, spread over the floor from the twin seed"}
              jitter_m: {type: number, minimum: 0, maximum: 2, default: 0.15, description: "Each visit aims within this of the stop, in x and y"}
              detour_prob: {type: number, minimum: 0, maximum: 1, default: 0.0, description: "Chance of heading for another stop than the loop's next"}
              pause_prob: {type: number, minimum: 0, maximum: 1, default: 0.5, description: "Chance of pausing at a stop"}
              pause_s:
                type: array
                items: {type: number, minimum: 0, maximum: 600}
                minItems: 2
                maxItems: 2
                default: [2.0, 8.0]
                description: "[min, max] length of a pause, drawn uniformly"
          speed_min_m_s: {type: number, exclusiveMinimum: 0, maximum: 2, default: 0.3, description: "Cruise speed is drawn per leg between min and max"}
          speed_max_m_s: {type: number, exclusiveMinimum: 0, maximum: 2, default: 0.5}
          max_turn_rate_deg_s: {type: number, exclusiveMinimum: 0, maximum: 180, default: 15, description: "With frames up to ~1.4 s apart this keeps consecutive frames within ~20 deg of yaw"}
          max_turn_accel_deg_s2: {type: number, exclusiveMinimum: 0, maximum: 1000, default: 60}
          radius_m: {type: number, minimum: 0.05, maximum: 1, default: 0.3, description: "The robot never comes closer than this to an obstacle"}
          clearance_m: {type: number, minimum: 0, maximum: 1, default: 0.15, description: "Extra margin kept by the path planner"}
          lookahead_m: {type: number, exclusiveMinimum: 0, maximum: 2, default: 0.15, description: "Waypoint switching distance of the path follower"}
          explore_scale_m: {type: number, exclusiveMinimum: 0, default: 4.0, description: "Nearer unvisited cells are preferred with weight exp(-distance / scale)"}
          turn_speed_m_s: {type: number, minimum: 0, maximum: 1, default: 0.1, description: "Forward speed kept while turning (on an arc, not on the spot)"}
          camera_forward_m: {type: number, minimum: 0, maximum: 1, default: 0.2, description: "Camera ahead of the rotation centre; truth and labels are the camera centre"}
      changes:
        type: array
        default: []
        description: "How the site differs in a session from the surveyed one, as in a real building (docs/twin.md): a gateway moved or switched off, a box added (a closed door, an obstacle). site.json keeps the surveyed site; each change is written to truth/changes/<session>.json"
        items:
          type: object
          additionalProperties: false
          required: [session, kind]
          properties:
            session: {type: string, pattern: "^s[0-9]+$"}
            kind: {enum: [move_gateway, gateway_off, add_box]}
            gateway: {type: string, description: "move_gateway, gateway_off: the gateway's name"}
            by_m:
              type: array
              items: {type: number}
              minItems: 2
              maxItems: 3
              description: "move_gateway: [dx, dy] or [dx, dy, dz] in metres"
            box: {type: object, description: "add_box: a box as in the world file (name, min, max, z, material); its material's wall class sets its COST-231 loss"}
      radio:
        type: object
        default: {}
        additionalProperties: false
        description: "BLE propagation and gateway behaviour; defaults and their sources are in docs/twin.md"
        properties:
          rssi_1m_dbm: {type: number, minimum: -90, maximum: -30, default: -59}
          rssi_1m_spread_db: {type: number, minimum: 0, maximum: 10, default: 2.0, description: "Std of each gateway's RSSI at 1 m"}
          tx_power_spread_db: {type: number, minimum: 0, maximum: 10, default: 1.0, description: "Std of each beacon's transmit power"}
          path_loss_exponent:
            type: array
            items: {type: number, minimum: 1, maximum: 6}
            minItems: 2
            maxItems: 2
            default: [1.8, 3.0]
            description: "[min, max]: each gateway's log-distance exponent is drawn uniformly in this range"
          wall_loss_db:
            type: object
            default: {}
            additionalProperties: false
            description: "COST-231 multi-wall loss per wall crossed"
            properties:
              light: {type: number, minimum: 0, maximum: 30, default: 3.4}
              heavy: {type: number, minimum: 0, maximum: 40, default: 6.9}
          shadowing_sigma_db: {type: number, minimum: 0, maximum: 15, default: 5.0}
          shadowing_decorrelation_m: {type: number, exclusiveMinimum: 0, maximum: 50, default: 3.0}
          drift_sigma_db: {type: number, minimum: 0, maximum: 10, default: 2.0, description: "Std of each gateway's slow drift within a session"}
          drift_tau_s: {type: number, exclusiveMinimum: 0, default: 600}
          rician_k_db: {type: number, minimum: -30, maximum: 30, default: 0.0, description: "Rician K-factor of the fast fading; very low means Rayleigh"}
          channel_offset_sigma_db: {type: number, minimum: 0, maximum: 10, default: 1.5, description: "Fixed gain difference between the 3 advertising channels, per gateway"}
          heading_loss_db: {type: number, minimum: 0, maximum: 30, default: 8.0, description: "Robot beacons: loss when the gateway is straight behind the antenna lobe"}
          sensitivity_dbm: {type: number, minimum: -130, maximum: -60, default: -100}
          loss_base: {type: number, minimum: 0, maximum: 1, default: 0.05, description: "Packet loss close to a gateway"}
          loss_d50_m: {type: number, exclusiveMinimum: 0, default: 14.0, description: "Distance at which half the remaining packets are lost"}
          loss_width_m: {type: number, exclusiveMinimum: 0, default: 3.0}
          interference_noise_db: {type: number, minimum: 0, maximum: 20, default: 4.0, description: "Extra RSSI noise std in the interference zone"}
          interference_loss: {type: number, minimum: 0, maximum: 1, default: 0.3, description: "Extra packet loss in the interference zone"}
          adv_delay_max_ms: {type: number, minimum: 0, maximum: 10, default: 10, description: "BLE advDelay added to every advertising interval"}
          clock_offset_sigma_s: {type: number, minimum: 0, maximum: 60, default: 0.4, description: "Std of each gateway's clock offset"}
          clock_drift_ppm: {type: number, minimum: 0, maximum: 1000, default: 20}
          upload_interval_s: {type: number, minimum: 0.1, maximum: 60, default: 1.0}
          upload_jitter_s: {type: number, minimum: 0, maximum: 1, default: 0.05}
          duplicate_filter: {type: boolean, default: true, description: "Each upload reports every beacon at most once (its latest advert), as a Minew G1 with duplicate filtering does; false reports every advert heard"}
          latency_median_s: {type: number, minimum: 0, maximum: 5, default: 0.05, description: "Network latency, log-normal"}
          missed_upload_prob: {type: number, minimum: 0, maximum: 1, default: 0.01}
          dropout_rate_per_h: {type: number, minimum: 0, maximum: 100, default: 2.0, description: "Gateway drop-outs per hour"}
          dropout_mean_s: {type: number, minimum: 0, maximum: 3600, default: 10.0}

  parse:
    type: object
    default: {}
    additionalProperties: false
    properties:
      rssi_min_dbm: {type: integer, minimum: -200, maximum: 0, default: -110, description: "Readings below are physically implausible and quarantined"}
      rssi_max_dbm: {type: integer, minimum: -100, maximum: 20, default: 0}
      session_slack_s: {type: number, minimum: 0, default: 5, description: "Readings this far outside the session's span are still accepted"}

  keyframes:
    type: object
    default: {}
    additionalProperties: false
    description: Which images SfM reconstructs, and how the other images get their pose (docs/sfm.md).
    properties:
      select: {enum: [time, motion, all], default: time, description: "time: the image nearest each multiple of interval_s; motion: a new keyframe once the optical flow from the last one reaches min_flow_px; all: every usable image"}
      interval_s: {type: number, exclusiveMinimum: 0, maximum: 60, default: 1.0, description: "Keyframe spacing in seconds with select: time"}
      min_flow_px: {type: number, exclusiveMinimum: 0, maximum: 1000, default: 40, description: "Median optical flow in pixels since the last keyframe that makes a new one (select: motion)"}
      max_interval_s: {type: number, exclusiveMinimum: 0, maximum: 60, default: 2.0, description: "Longest time between keyframes with select: motion, however little the view changes"}
      others: {enum: [interpolate, register], default: interpolate, description: "Non-keyframes: interpolated in time between registered images, or registered into the model (on a 5 Hz twin session: p95 label error 8.8 instead of 22.6 mm, for 4.1x the SfM CPU time; docs/sfm.md)"}

  sfm:
    type: object
    default: {}
    additionalProperties: false
    description: pycolmap feature extraction, matching and mapping (docs/sfm.md).
    properties:
      max_num_features: {type: integer, minimum: 64, maximum: 65536, default: 2048, description: "SIFT features per image"}
      first_octave: {type: integer, minimum: -1, maximum: 4, default: 0, description: "SIFT first octave; -1 upsamples the image first (slower, more small features)"}
      matcher: {enum: [sequential, exhaustive], default: sequential, description: "sequential: each keyframe with the next `overlap` ones in time, each reference image with the keyframes most like it (reference_pairs), and loop closures (loop_pairs); exhaustive: all pairs"}
      overlap: {type: integer, minimum: 1, maximum: 1000, default: 10, description: "Keyframes ahead in time that each keyframe is matched with (matcher: sequential)"}
      reference_pairs: {type: integer, minimum: 0, default: 40, description: "Keyframes each reference image is matched with: those most like it by image retrieval on the session's own SIFT vocabulary (docs/sfm.md); 0 matches it with every keyframe, as do sessions with no more keyframes than this"}
      loop_pairs: {type: integer, minimum: 0, default: 2, description: "Loop closures: each keyframe is also matched with this many of the keyframes most like it further than `overlap` away in time (0: none)"}
      vocabulary_words: {type: integer, minimum: 16, default: 1024, description: "Visual words of the session's retrieval vocabulary (pycolmap.VisualIndex), trained on 200,000 of its own descriptors"}
      mapper: {enum: [auto, incremental, global, chunks], default: auto, description: "auto: incremental up to global_above keyframes, global (GLOMAP) above; chunks: a session longer than chunk_images keyframes is mapped as overlapping chunks, each its own job, then merged (docs/sfm.md: not yet the default, as its merged labels miss the targets at 900 s)"}
      global_above: {type: integer, minimum: 0, default: 1000, description: "With mapper: auto, sessions with more keyframes use global mapping. Measured (benchmarks/sfm.py, docs/sfm.md): incremental takes less CPU time up to 1000 keyframes (341 s against 514 s), global at 1400 (756 s against 2072 s); between 1000 and 1400 is not measured"}
      chunk_images: {type: integer, minimum: 10, default: 300, description: "The most keyframes in one chunk (mapper: chunks): a chunk spans the time in which the keyframe selection can pick this many"}
      chunk_overlap: {type: integer, minimum: 3, default: 50, description: "Keyframes each chunk shares with the next, through which the merge joins them"}
      min_registered_fraction: {type: number, minimum: 0, maximum: 1, default: 0.5, description: "The map step fails, naming the session, when its largest model holds fewer of the keyframes (the others are interpolated or left unlabelled; the audit reports the fraction)"}
      fallback: {type: boolean, default: true, description: "For a session mapped whole (a chunk: only where its references cannot place the incremental model at all; the merge takes out what they dispute): when an incremental model, after the keyframes it lacks are registered into it, still does not align (the align step's check, align.*), aligns in more than one part, or misses a stretch longer than poses.max_gap_s, map globally too and keep the model that aligns more keyframes; map.json says why it ran (docs/sfm.md)"}
      seed: {type: integer, minimum: 0, default: 0, description: "Random seed of the two-view RANSAC in matching and of the mappers"}
      deterministic: {type: boolean, default: true, description: "Run map on one thread: the models and poses are then byte-identical from run to run (the threaded mapper is not); with 2 sessions or more, Snakemake runs two map jobs side by side on 2 cores. Features and match use every core either way: their databases are byte-identical whatever the threads (docs/sfm.md)"}

  align:
    type: object
    default: {}
    additionalProperties: false
    description: Sim3 from the reference images' surveyed centres (docs/sfm.md).
    properties:
      min_common_images: {type: integer, minimum: 2, default: 3, description: "Registered reference images needed; fewer fails the session, naming them. 2 are enough with planar_prior"}
      max_error_m: {type: number, exclusiveMinimum: 0, default: 0.25, description: "RANSAC inlier threshold, and the largest RMSE of the kept reference images after alignment"}
      max_outlier_fraction: {type: number, minimum: 0, maximum: 0.5, default: 0.2, description: "Share of the registered reference images (rounded down) whose worst residuals may be left out of the RMSE as registered in the wrong place; each one is listed in align/<s>.json"}
      max_speed_m_s: {type: number, exclusiveMinimum: 0, default: 1.0, description: "Fastest the camera can move; where the aligned camera centres jump faster (plus align.max_error_m), the track is split, and a piece that no reference image confirms is left unregistered (docs/sfm.md)"}
      min_kept_fraction: {type: number, minimum: 0, maximum: 1, default: 0.5, description: "Share of the keyframes that must lie on a confirmed part of the track; fewer fails the session, listing the images left out"}
      planar_prior: {type: boolean, default: true, description: "When the registered reference images are fewer than 3 or stand in a line (a corridor), take the vertical from the plane of the camera centres (a ground robot's camera keeps its height) and fit the similarity in that floor plane; false fails such a session, saying so (docs/sfm.md)"}

  poses:
    type: object
    default: {}
    additionalProperties: false
    properties:
      source: {enum: [sfm, truth, trajectory], default: sfm, description: "truth uses the twin's true image poses without SfM: for ablations and paper-scale runs without rendering; trajectory labels each window from the session's trajectory file (the robot's own localisation, docs/data-format.md), with no SfM job. With sfm, a recorded session with a trajectory and no images is labelled by its trajectory, and one with both is audited against it"}
      max_gap_s: {type: number, minimum: 0, default: 5, description: "Images without an SfM pose are interpolated in time between registered images at most this far apart (and extrapolated this far before the first and after the last), and window centres between trajectory poses; others get no position"}
      max_off_floor_m: {type: number, exclusiveMinimum: 0, default: 0.15, description: "An SfM label whose camera centre lies further than this off the plane through the session's camera centres (a ground robot's camera keeps its height) is flagged off_floor and not used (docs/sfm.md)"}
      min_points: {type: integer, minimum: 0, default: 15, description: "An SfM label whose image sees fewer of the model's 3-D points is flagged few_points and not used (15: the fewest inliers the mapper registers an image from)"}
      max_reprojection_px: {type: number, exclusiveMinimum: 0, default: 2.0, description: "An SfM label whose image's observations reproject with a larger mean error (pixels) is flagged reprojection and not used (docs/sfm.md)"}
      trajectory:
        type: object
        default: {}
        additionalProperties: false
        description: "How a session's trajectory file maps to the beacon's position (docs/real-data.md)"
        properties:
          beacon_offset_m:
            type: array
            items: {type: number}
            minItems: 3
            maxItems: 3
            default: [0.0, 0.0, 0.0]
            description: "The beacon's position relative to the tracked point, in the robot frame (x forward, y left, z up, metres); a horizontal part needs the trajectory's yaw"
          clock_offset_s: {type: number, default: 0.0, description: "Collector time minus trajectory time: added to every trajectory time (for example the lag of a ROS clock behind the collector's)"}

  filter:
    type: object
    default: {}
    additionalProperties: false
    description: "Filter each (gateway, beacon) RSSI series before windowing (docs/filters.md). No state crosses a gap longer than interpolate.max_gap_s."
    properties:
      method: {enum: [none, kalman, moving_average, fourier, particle, grey], default: none, description: "none keeps the raw readings: the default, because on the real recording no filter lowered the mean model error (benchmarks/filters.py; docs/measurements/filters.md has the tables)"}
      causal: {type: boolean, default: true, description: "true: each output reads only past and present readings, as a live locator must (the default, so a model trains on what it will see live); false: the offline variant where there is one (kalman: RTS smoother, moving_average: centred window, fourier: zero phase); particle and grey are causal only"}
      kalman:
        type: object
        default: {}
        additionalProperties: false
        properties:
          process_var_db2_per_s: {type: number, exclusiveMinimum: 0, default: 4.0, description: "Growth of the level's variance per second between readings (dB^2/s): how fast the mean power may change as the robot moves"}
          measurement_var_db2: {type: number, exclusiveMinimum: 0, default: 25.0, description: "Variance of one reading about the mean (dB^2): fast fading with Rician K 0 dB spreads readings by about 5 dB"}
      moving_average:
        type: object
        default: {}
        additionalProperties: false
        properties:
          window_s: {type: number, exclusiveMinimum: 0, default: 3.0, description: "Width of the time window averaged (trailing when causal, centred otherwise)"}
      fourier:
        type: object
        default: {}
        additionalProperties: false
        properties:
          cutoff_hz: {type: number, exclusiveMinimum: 0, default: 0.2, description: "Butterworth low-pass cut-off; must be below grid_hz / 2"}
          order: {type: integer, minimum: 1, maximum: 8, default: 2}
          grid_hz: {type: number, exclusiveMinimum: 0, default: 4.0, description: "Rate of the time grid the readings are laid on before filtering"}
      particle:
        type: object
        default: {}
        additionalProperties: false
        properties:
          particles: {type: integer, minimum: 10, maximum: 100000, default: 500}
          process_sd_db_per_sqrt_s: {type: number, exclusiveMinimum: 0, default: 2.0, description: "Random-walk spread of the level per square root of a second (sqrt of kalman.process_var_db2_per_s)"}
          measurement_sd_db: {type: number, exclusiveMinimum: 0, default: 5.0, description: "Sd of the Gaussian likelihood of one reading"}
          seed: {type: integer, minimum: 0, default: 0, description: "Seeds the draws, together with each series' gateway and beacon"}
      grey:
        type: object
        default: {}
        additionalProperties: false
        properties:
          readings: {type: integer, minimum: 3, maximum: 100, default: 4, description: "Readings in the GM(1,1) model's window (the current one and those before it)"}
          offset_db: {type: number, exclusiveMinimum: 0, default: 120, description: "Added before fitting so that every value is positive, as GM(1,1) needs; must exceed -parse.rssi_min_dbm"}

  window:
    type: object
    default: {}
    additionalProperties: false
    properties:
      seconds: {type: number, exclusiveMinimum: 0, maximum: 3600, default: 1, description: "Width of a window; one dataset row per target beacon and window"}
      agg: {enum: [mean, median, max, last], default: mean, description: "How a gateway's readings of a beacon within one window become one RSSI value"}
      clock: {enum: [collector, gateway], default: collector, description: "Time base: readings corrected per gateway to the collector's clock (estimated from received_at), or the gateways' own timestamps as sent"}

  interpolate:
    type: object
    default: {}
    additionalProperties: false
    properties:
      max_gap_s: {type: number, minimum: 0, default: 10, description: "Longest time between the measured values around a gap that is still bridged linearly (also bounds the image spacing a window's label may be interpolated over); 0 fills nothing"}

  split:
    type: object
    default: {}
    additionalProperties: false
    properties:
      method: {enum: [sequential, bhattacharyya], default: bhattacharyya, description: "sequential: three contiguous time ranges; bhattacharyya: time blocks dealt so the splits' label histograms match (a sequential cut of a few sessions leaves val and test where train has hardly been)"}
      fractions:
        type: array
        items: {type: number, minimum: 0, maximum: 1}
        minItems: 3
        maxItems: 3
        default: [0.7, 0.15, 0.15]
        description: "Fractions of rows for train, val and test; they must sum to 1"
      block_s: {type: number, exclusiveMinimum: 0, default: 10, description: "Shortest length of the contiguous time blocks the bhattacharyya method deals to the splits (30-s blocks are too few on a few minutes of walk to meet the fractions; 15- and 20-s ones leave less of val in train's cells)"}
      blocks: {type: integer, minimum: 3, default: 40, description: "How many blocks the bhattacharyya method cuts a long recording into: a block lasts the sessions' walked time over this, and at least block_s, so that on a long recording the sequence windows keep their history (no window crosses into a block of another split)"}
      guard_s: {type: number, minimum: 0, default: 2, description: "Training rows within this many seconds of a val or test row of their session become the guard: kept in the dataset (its own table), used by no model, so no model trains a second away from where it is scored (0: off). The guard comes out of train only; val and test keep their rows"}
      seed: {type: integer, minimum: 0, default: 0, description: "Seeds the bhattacharyya method's starting deals"}
      tolerance: {type: number, minimum: 0, maximum: 0.5, default: 0.02, description: "Largest allowed |achieved - requested| fraction per split for the bhattacharyya method"}
      bin_m: {type: number, exclusiveMinimum: 0, default: 1.0, description: "Cell size of the 2-D label histograms behind the Bhattacharyya coefficient"}

  coverage:
    type: object
    default: {}
    additionalProperties: false
    description: "Where the dataset covers the floor, and where the models fail (docs/coverage.md)"
    properties:
      cell_m: {type: number, minimum: 0.1, maximum: 10, default: 1.0, description: "Side of the square grid cells over the floor plan that windows and test errors are counted in"}
      thin_windows: {type: integer, minimum: 1, default: 10, description: "A free cell with fewer labelled windows (all splits together) than this is thinly covered"}

  drift:
    type: object
    default: {}
    additionalProperties: false
    description: "Radio-map drift between sessions: the same places compared gateway by gateway (docs/coverage.md)"
    properties:
      cell_m: {type: number, exclusiveMinimum: 0, maximum: 10, default: 1.0, description: "Windows of two sessions whose labels fall in one square cell of this side stand at the same place; a third of the shadowing's decorrelation distance (3 m in the twin, 6-10 m in 3GPP TR 38.901 indoor), so the shadowing is nearly the same across a cell"}
      min_cells: {type: integer, minimum: 2, default: 10, description: "Cells a session must share with the others for its gateway to be compared; fewer leaves it untested"}
      significance: {type: number, exclusiveMinimum: 0, maximum: 0.5, default: 0.01, description: "Family-wise false-flag rate over all (session, gateway) tested in an unchanged site (Bonferroni: each test at significance / tests)"}
      trend_degree: {type: integer, minimum: 0, maximum: 3, default: 2, description: "Degree of the polynomial in time that takes each session's slow gain drift out before its cells are compared (0: a constant offset only). A drift that wanders over a time scale near the session's length bends within it, and a line leaves the bend as a smooth pattern over the cells: on development twins (benchmarks/drift_detector.py, seeds 140-159) 1 gave 5 times the nominal share of shape p-values below the per-test level in unchanged sessions, 2 the nominal share, and both found every 2- and 3-m move"}

  publish:
    type: object
    default: {}
    additionalProperties: false
    description: "How results/dataset/ is written for publishing (docs/dataset.md)"
    properties:
      pseudonymise_macs: {type: boolean, default: false, description: "Replace every MAC address in the published files (the rows' beacon, site/site.json's beacons and gateways) by its keyed hash (HMAC-SHA256 under the key in mac_key_file, first 12 hex digits); the card says which. Off: the MACs are the robot's own beacons and the site's gateways, no person's device, and a user can match them with the raw data"}
      mac_key_file: {type: string, default: "", description: "With pseudonymise_macs: a file holding the secret key, kept out of the dataset and the repository (e.g. `openssl rand -hex 32 > ~/.visrssi-mac-key`); the same key gives the same pseudonyms in every build"}

  survey:
    type: object
    default: {}
    additionalProperties: false
    description: "The waypoints proposed for the next session (docs/coverage.md)"
    properties:
      waypoints: {type: integer, minimum: 1, maximum: 1000, default: 20, description: "How many cells to propose, best first"}
      error_quantile: {type: number, minimum: 0, maximum: 1, default: 0.75, description: "A test cell whose mean error (best model) lies above this quantile of the test cells' errors counts as high-error"}

  models:
    description: >
      One entry per localisation model (docs/models.md). Defaults follow the original work
      (Puglisi et al. 2022) in window lengths, 1-4 FC layers and hidden 128 for the per-gateway
      LSTMs; every network's lr is 1e-3 (the Transformer's 5e-4), because the original's 1e-4
      needs hundreds of epochs. train.search can choose lr, width, window and weight decay on val.
    type: object
    default: {}
    additionalProperties: false
    properties:
      knn:
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true}
          window_s: {type: number, exclusiveMinimum: 0, default: 1, description: "Seconds of RSSI history in one fingerprint"}
          k_candidates: {type: array, items: {type: integer, minimum: 1}, minItems: 1, default: [1, 2, 3, 5, 7, 10, 15, 20, 30, 50], description: "k is the candidate with the lowest val error"}
          weights: {enum: [uniform, distance], default: uniform}
      mlp:
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true}
          window_s: {type: number, exclusiveMinimum: 0, default: 3}
          hidden: {type: integer, minimum: 1, default: 128}
          fc_layers: {type: integer, minimum: 1, maximum: 8, default: 3, description: "Linear layers, the output layer included"}
          lr: {type: number, exclusiveMinimum: 0, default: 1.0e-3}
          weight_decay: {type: number, minimum: 0, default: 0, description: "Adam L2 penalty"}
      rnn: &recurrent
        description: Elman RNN over the window, then an FC head.
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true}
          window_s: {type: number, exclusiveMinimum: 0, default: 20}
          hidden: {type: integer, minimum: 1, default: 64}
          layers: {type: integer, minimum: 1, maximum: 4, default: 1, description: "Stacked recurrent layers"}
          fc_layers: {type: integer, minimum: 1, maximum: 8, default: 2, description: "Linear layers in the head, the output layer included"}
          fc_hidden: {type: integer, minimum: 1, default: 64}
          lr: {type: number, exclusiveMinimum: 0, default: 1.0e-3}
          weight_decay: {type: number, minimum: 0, default: 0, description: "Adam L2 penalty"}
      gru:
        description: GRU over the window, then an FC head.
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true}
          window_s: {type: number, exclusiveMinimum: 0, default: 15}
          hidden: {type: integer, minimum: 1, default: 64}
          layers: {type: integer, minimum: 1, maximum: 4, default: 1}
          fc_layers: {type: integer, minimum: 1, maximum: 8, default: 2}
          fc_hidden: {type: integer, minimum: 1, default: 64}
          lr: {type: number, exclusiveMinimum: 0, default: 1.0e-3}
          weight_decay: {type: number, minimum: 0, default: 0, description: "Adam L2 penalty"}
      lstm:
        <<: *recurrent
        description: LSTM over the window, then an FC head.
      bigru:
        <<: *recurrent
        description: Bidirectional GRU over the window, then an FC head.
      bilstm:
        <<: *recurrent
        description: Bidirectional LSTM over the window, then an FC head.
      per_gateway_lstm:
        description: One LSTM per gateway over its own RSSI; the final states feed an MLP.
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true}
          window_s: {type: number, exclusiveMinimum: 0, default: 20}
          hidden: {type: integer, minimum: 1, default: 128}
          fc_layers: {type: integer, minimum: 1, maximum: 8, default: 4}
          fc_hidden: {type: integer, minimum: 1, default: 128}
          lr: {type: number, exclusiveMinimum: 0, default: 1.0e-3, description: "Adam, halved every train.lr_halve_every epochs; the original's 1e-4 needs hundreds of epochs (docs/models.md)"}
          weight_decay: {type: number, minimum: 0, default: 0, description: "Adam L2 penalty"}
      transformer:
        description: Transformer encoder (pre-norm, learned positions) over the window, read at the last step.
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true}
          window_s: {type: number, exclusiveMinimum: 0, default: 20}
          d_model: {type: integer, minimum: 1, default: 64}
          heads: {type: integer, minimum: 1, default: 4, description: "Must divide d_model"}
          layers: {type: integer, minimum: 1, maximum: 8, default: 2}
          feedforward: {type: integer, minimum: 1, default: 128}
          dropout: {type: number, minimum: 0, maximum: 0.9, default: 0.1}
          fc_layers: {type: integer, minimum: 1, maximum: 8, default: 2}
          fc_hidden: {type: integer, minimum: 1, default: 64}
          lr: {type: number, exclusiveMinimum: 0, default: 5.0e-4}
          weight_decay: {type: number, minimum: 0, default: 0, description: "Adam L2 penalty"}
      centroid:
        description: The training labels' mean for every window; it learns nothing from the radio, so every model must beat it (the model table says which do on val).
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true}
      geometric:
        description: Log-distance ranging plus trilateration; needs gateway positions in site.json, no training.
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true, description: "Also needs every gateway's position in site.json"}
          method: {enum: [weighted_centroid, least_squares], default: weighted_centroid, description: "weighted_centroid measured 2.6 m against 4.4 m for least_squares on the twin (docs/models.md)"}
          rssi_at_1m_dbm: {type: number, minimum: -120, maximum: 0, default: -59}
          path_loss_exponent: {type: number, minimum: 1, maximum: 6, default: 2.5, description: "Mid-range of the indoor literature values (1.8-3)"}
          beacon_height_m: {type: number, minimum: 0, maximum: 10, default: 1.0}
      gaussian_process:
        description: Gaussian-process regression of (x, y) on the fingerprint (scikit-learn; Kolakowski 2021's model), constant x RBF + white-noise kernel fitted by maximum likelihood.
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true}
          window_s: {type: number, exclusiveMinimum: 0, default: 1}
          length_scale: {type: number, exclusiveMinimum: 0, default: 1.0, description: "The RBF's starting length scale, in z-score units (then fitted)"}
          max_train_samples: {type: integer, minimum: 10, default: 3000, description: "A GP costs n^3: above this, training windows evenly spread in time"}
      random_forest:
        description: Random forest regression of (x, y) on the fingerprint (scikit-learn; Kolakowski 2021's model); one forest per train seed.
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true}
          window_s: {type: number, exclusiveMinimum: 0, default: 1}
          trees: {type: integer, minimum: 1, default: 100}
          min_samples_leaf: {type: integer, minimum: 1, default: 1}
          max_features: {type: number, exclusiveMinimum: 0, maximum: 1, default: 1.0, description: "Share of the features tried at each split"}

  train:
    description: Gradient training of the neural models (each model's lr is in its models entry).
    type: object
    default: {}
    additionalProperties: false
    properties:
      seed: {type: integer, minimum: 0, default: 0}
      seeds: {type: integer, minimum: 1, default: 3, description: "Trainings per model, seeds seed .. seed + seeds - 1: metrics.json gives their mean and spread and their averaged (ensemble) estimates; the first seed's model is saved"}
      max_epochs: {type: integer, minimum: 1, default: 200, description: "A cap far enough that patience, the rule, stops a network that has converged; both deterministic"}
      time_budget_s: {type: number, exclusiveMinimum: 0, default: 1800, description: "Per model, a safety cap only: a stop by it depends on the machine and is reported in metrics.json (stopped_by: time_budget)"}
      batch_size: {type: integer, minimum: 1, default: 64}
      lr_halve_every: {type: integer, minimum: 1, default: 100, description: "StepLR: epochs between halvings of the lr"}
      patience: {type: integer, minimum: 1, default: 8, description: "Epochs without a better smoothed val error before stopping"}
      val_smoothing: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0, description: "Weight of the past in the val error's moving average over epochs, which picks the best epoch and counts patience; 0 is the epoch's own error (docs/models.md, \"Training\")"}
      augment:
        description: Per-batch perturbations of the training windows (docs/models.md, "Augmentation"); 0 is off.
        type: object
        default: {}
        additionalProperties: false
        properties:
          receiver_dropout: {type: number, minimum: 0, maximum: 1, default: 0, description: "Chance that a sample loses one receiver's whole window (set to its mean)"}
          rssi_jitter_db: {type: number, minimum: 0, default: 0, description: "Std of Gaussian noise added to every RSSI cell, dB"}
          time_shift_s: {type: number, minimum: 0, default: 0, description: "The window lags its label by a uniform 0..this many seconds"}
      search:
        description: Optuna search per neural model on the val split (docs/models.md, "Model selection"); costs `trials` trainings per model.
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: false}
          trials: {type: integer, minimum: 1, default: 12, description: "Trainings per model (TPE, seeded by train.seed)"}
          time_cap_s: {type: number, exclusiveMinimum: 0, default: 3600, description: "Per model, a safety cap: past it no new trial starts and the best trial so far wins (reported as search.stopped_by: time_cap)"}

  pretrain:
    description: >
      Pretraining on a radio-only twin of the recorded site (docs/models.md, "Pretraining on a twin
      of the recorded site"); only with source: recorded. The radio model is fitted per gateway to the
      training windows (results/pretrain/radio_fit.json), walks over the site's free floor sample
      windows with it (results/pretrain/windows.parquet), and each network trains on those before
      it trains on the recording.
    type: object
    default: {}
    additionalProperties: false
    properties:
      enabled: {type: boolean, default: true}
      source: {enum: [path_loss, gaussian_process], default: gaussian_process, description: "The twin's shadowing: a fresh field with the fitted spread (path_loss) or the Gaussian-process radio map fitted to the training windows"}
      walks: {type: integer, minimum: 1, default: 8, description: "Twin walks sampled"}
      walk_duration_s: {type: number, exclusiveMinimum: 0, default: 600, description: "Each walk's length (one window a second)"}
      walk: {enum: [explore, patrol], default: explore, description: "The twin robot's walk (twin.robot gives its other settings)"}
      advertising_interval_ms: {type: number, exclusiveMinimum: 0, default: 100, description: "The recorded beacon's advertising interval (site.json does not give it)"}
      beacon_height_m: {type: number, exclusiveMinimum: 0, default: 1.0, description: "The beacon's height over the floor; the radio fit's distances use it"}
      map_max_samples: {type: integer, minimum: 10, default: 1000, description: "Training windows per gateway the radio map's Gaussian process fits (cost grows with the cube)"}
      seed: {type: integer, minimum: 0, default: 0}
      max_epochs: {type: integer, minimum: 1, default: 30, description: "Epochs on the twin's windows at most, before training on the recording"}
      patience: {type: integer, minimum: 1, default: 5, description: "Pretraining epochs without a better val error (the recording's val) before it stops"}

  track:
    description: >
      Map-aware tracking (docs/models.md, "Map-aware tracking"): a causal particle filter over a
      model's per-window estimates whose particles never cross site.json's walls nor move faster
      than align.max_speed_m_s. Every model job reports its tracked errors; `enabled` makes the
      live locator apply it.
    type: object
    default: {}
    additionalProperties: false
    properties:
      enabled: {type: boolean, default: false}
      particles: {type: integer, minimum: 10, default: 500}
      motion_sd_m_per_sqrt_s: {type: number, exclusiveMinimum: 0, default: 0.5, description: "Random-walk spread of a particle per square-root second"}
      seed: {type: integer, minimum: 0, default: 0}

  evaluate:
    type: object
    default: {}
    additionalProperties: false
    properties:
      rec_step_m: {type: number, exclusiveMinimum: 0, default: 0.05, description: "Threshold step of the REC curves"}
      ablation_model: {enum: [knn, mlp, rnn, gru, lstm, bigru, bilstm, per_gateway_lstm, transformer, gaussian_process, random_forest], default: per_gateway_lstm}
      ablation_percents:
        description: Shares of the training data (whole segments drawn with train.seed, nested) for the training-size ablation
        type: array
        items: {type: integer, minimum: 1, maximum: 100}
        minItems: 1
        default: [25, 50, 75, 100]
