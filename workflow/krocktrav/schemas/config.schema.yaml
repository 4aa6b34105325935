$schema: "https://json-schema.org/draft/2020-12/schema"
title: krocktrav study configuration
description: >
  Every key of config.yaml. Unknown keys, wrong types and out-of-range values stop the
  run before any job starts (krocktrav.config.validate). Defaults are filled in here.
type: object
additionalProperties: false
required: [maps]
properties:
  maps_dir:
    type: string
    minLength: 1
    default: maps
    description: folder of map specs (one YAML per map)
  results:
    type: string
    minLength: 1
    default: results
    description: folder for every output
  shadow:
    enum: [null, minimal, copy-minimal, shallow, full]
    default: null
    description: >
      Snakemake shadow mode of every rule; the test suite runs the small study with
      minimal, where a job sees only its declared inputs (proof that every file a job
      reads is declared)
  maps:
    type: object
    additionalProperties: false
    required: [train, test]
    description: roles of the maps, as lists of glob patterns over map names
    properties:
      train: {type: array, items: {type: string}, minItems: 1}
      validation:
        type: array
        items: {type: string}
        default: []
        description: training-family maps held out for validation (dataset.validation_by = maps)
      test: {type: array, items: {type: string}, minItems: 1}
      calibration: {type: string, default: flat, description: the flat calibration map}
  robot:
    type: object
    additionalProperties: false
    default: {}
    properties:
      urdf: {type: string, default: robots/krock/krock.urdf}
      gait: {type: string, enum: [low, normal, high], default: normal}
  simulation:
    type: object
    additionalProperties: false
    default: {}
    properties:
      seeds:
        type: array
        items: {type: integer, minimum: 0}
        minItems: 1
        uniqueItems: true
        default: [0]
        description: one simulation job per map and seed
      calibration_seeds:
        type: array
        items: {type: integer, minimum: 0}
        minItems: 1
        uniqueItems: true
        default: [0]
      episodes_per_job: {type: integer, minimum: 1, default: 10}
      episode_s: {type: number, exclusiveMinimum: 0, default: 10.0, description: simulated seconds per episode}
      pose_rate_hz: {type: number, exclusiveMinimum: 0, maximum: 240, default: 50}
      spawn: {type: string, enum: [random, flat], default: random}
      drop_height_m: {type: number, minimum: 0, maximum: 1, default: 0.05}
      settle_s: {type: number, minimum: 0, default: 1.0, description: simulated seconds standing still after the drop}
      edge_margin_m: {type: number, minimum: 0, default: 0.44}
      max_tilt_rad: {type: number, exclusiveMinimum: 0, default: 2.0}
  cleaning:
    type: object
    additionalProperties: false
    default: {}
    properties:
      drop_first_s: {type: number, minimum: 0, default: 1.0, description: simulated seconds dropped at each episode start (settle)}
      max_tilt_rad: {type: number, exclusiveMinimum: 0, default: 2.0}
      edge_margin_m: {type: number, minimum: 0, default: 0.44}
  advancement:
    type: object
    additionalProperties: false
    default: {}
    properties:
      window_s: {type: number, exclusiveMinimum: 0, default: 2.0, description: simulated seconds}
  patches:
    type: object
    additionalProperties: false
    default: {}
    properties:
      rate_hz: {type: number, exclusiveMinimum: 0, default: 10, description: poses per simulated second kept as samples}
      threshold_m:
        type: [number, "null"]
        default: null
        description: traversable iff advancement > threshold; null derives it from calibration
      threshold_fraction:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.28
        description: threshold = fraction x calibrated flat-ground advancement (0.20 m of 0.71 m in the reference)
      fill_m: {type: number, default: 0.0, description: height (relative to the pose) given to pixels outside the map}
      resolution_m: {type: number, exclusiveMinimum: 0, default: 0.02, description: patch pixel size; maps of any resolution are resampled to it (bilinear); pixels = extent / resolution}
      max_outside_fraction:
        type: number
        minimum: 0
        maximum: 1
        default: 1.0
        description: samples whose patch has a larger share of pixels off the map are dropped and counted (1 keeps all; outside_fraction flags them)
  dataset:
    type: object
    additionalProperties: false
    default: {}
    properties:
      validation_by:
        type: string
        enum: [maps, runs]
        default: runs
        description: "runs: hold out whole runs (map, seed, episode) of the training maps; maps: hold out the maps matching maps.validation (docs/patches.md)"
      validation_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.1, description: "share of training runs held out when validation_by is runs (rounded, at least one run)"}
      seed: {type: integer, minimum: 0, default: 0, description: seeds which runs are held out and the card's gallery picks}
  train:
    type: object
    additionalProperties: false
    default: {}
    properties:
      model: {type: string, default: microresnet}
      epochs: {type: integer, minimum: 1, default: 10}
      batch_size: {type: integer, minimum: 1, default: 128}
      lr: {type: number, exclusiveMinimum: 0, default: 0.001}
      weight_decay: {type: number, minimum: 0, default: 0.0}
      seed: {type: integer, minimum: 0, default: 0}
      threads: {type: integer, minimum: 1, default: 2}
      sweep:
        type: array
        minItems: 1
        default: [{}]
        description: each point overrides the keys above for one training job
        items:
          type: object
          additionalProperties: false
          properties:
            model: {type: string}
            epochs: {type: integer, minimum: 1}
            batch_size: {type: integer, minimum: 1}
            lr: {type: number, exclusiveMinimum: 0}
            weight_decay: {type: number, minimum: 0}
            seed: {type: integer, minimum: 0}
  mlflow:
    type: object
    additionalProperties: false
    default: {}
    properties:
      experiment: {type: string, minLength: 1, default: krock-traversability}
      tracking_uri:
        type: [string, "null"]
        default: null
        description: null = a SQLite store at <results>/mlflow.db
  plan:
    type: object
    additionalProperties: false
    default: {}
    description: planning on the oriented traversability maps and walking the plans in the simulator (docs/planning.md)
    properties:
      maps:
        type: array
        items: {type: string}
        default: ["*"]
        description: glob patterns over the test maps (maps.test) to plan and walk on
      methods:
        type: array
        items: {enum: [network, straight, terrain, truth]}
        minItems: 1
        uniqueItems: true
        default: [network, straight, terrain]
        description: "network: plan on the model's oriented maps; straight: walk the straight line; terrain: plan on a slope and step cost from the heightmap (no learning); truth: plan on maps measured in the simulator (costly: plan.truth)"
      pairs_per_map: {type: integer, minimum: 1, default: 2, description: seeded start/goal pairs per map}
      seed: {type: integer, minimum: 0, default: 0, description: seeds the start/goal pairs (with the map name)}
      min_distance_m: {type: number, exclusiveMinimum: 0, default: 3.0, description: shortest straight-line distance between a pair's start and goal}
      max_distance_m: {type: number, exclusiveMinimum: 0, default: 6.0, description: longest straight-line distance between a pair's start and goal}
      edge_margin_m: {type: number, minimum: 0, default: 1.5, description: "starts and goals lie at least this far inside the map's edge (the model's patch reaches about 1.4 m from the pose: closer, some headings are unknown)"}
      hard_below:
        type: number
        exclusiveMinimum: 0
        maximum: 1
        default: 0.5
        description: a pair's straight line must cross ground whose terrain-only probability (plan.terrain) is below this (hard ground)
      easy_above:
        type: number
        minimum: 0
        maximum: 1
        default: 0.9
        description: the first and last clear_m of a pair's straight line lie on ground whose terrain-only probability is at least this
      clear_m: {type: number, minimum: 0, default: 1.0, description: "length of easy ground after the start and before the goal along the line (room to turn: the gait cannot turn in place)"}
      stride_px:
        type: integer
        minimum: 1
        default: 5
        description: grid of the maps the plan stage makes itself (terrain, truth), in map samples; keep it equal to the traversability maps' stride so that every method plans on the same lattice
      headings:
        type: integer
        minimum: 4
        default: 32
        description: headings 2 pi k / K of the maps the plan stage makes itself (terrain, truth); keep it equal to the traversability maps'
      tolerance_m: {type: number, exclusiveMinimum: 0, default: 0.3, description: a trial reaches the goal when the pose is this close to it; the planner's goal region has the same radius}
      time_limit_s: {type: number, exclusiveMinimum: 0, default: 60.0, description: simulated seconds of walking per trial (after settling)}
      stuck_s: {type: number, exclusiveMinimum: 0, default: 5.0, description: a trial is stuck when the pose moved less than stuck_m over this many simulated seconds}
      stuck_m: {type: number, exclusiveMinimum: 0, default: 0.15}
      lookahead_m: {type: number, exclusiveMinimum: 0, default: 1.0, description: pure pursuit look-ahead along the path (shorter follows curves closer, longer sways less)}
      clearance_m: {type: number, minimum: 0, default: 0.2, description: "the planner reads, per heading, the worst probability within this distance of a point (the robot follows a path within a few tenths of a metre: a plan must not graze a wall)"}
      turn_radius_m:
        type: number
        exclusiveMinimum: 0
        default: 2.5
        description: "tightest arc the planner uses (measured on flat ground: 1.8-2.1 m at the gait's largest stride difference, benchmarks/robot_turning.py)"
      step_m: {type: number, exclusiveMinimum: 0, default: 0.5, description: length of the planner's motion primitives (straight and arcs)}
      start_heading:
        enum: [free, fixed]
        default: free
        description: "free: a plan may leave the start at any heading and the robot is placed facing it (the gait cannot turn on the spot: with 2 m arcs a goal-facing start with a wall 2 m ahead has no way round); fixed: the start pose's heading (the pairs' faces the goal, as the straight line does)"
      cost:
        type: object
        additionalProperties: false
        default: {}
        description: "edge cost = sum over the edge of ds x (length + failure_m x windows_per_m x (-log p)), p the calibrated probability: metres walked plus failure_m times -log of the path's success probability"
        properties:
          length: {type: number, minimum: 0, default: 1.0, description: cost per metre walked}
          failure_m: {type: number, minimum: 0, default: 20.0, description: "what a failure costs, in metres of walking: the detour worth taking to avoid a certain failure"}
          windows_per_m: {type: number, exclusiveMinimum: 0, default: 1.5, description: "independent traversability windows per metre (1.5: one per 0.67 m, the flat-ground advancement over the 2 s window): a path's success probability is prod p^(ds x windows_per_m)"}
          floor: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.001, description: probabilities below this count as this (keeps costs finite; unknown pixels stay forbidden)}
      terrain:
        type: object
        additionalProperties: false
        default: {}
        description: the terrain-only baseline's probability, 1 below the easy limit falling linearly to 0 at the hard limit, the smaller of slope and step (limits measured in robots/krock/README.md)
        properties:
          slope_deg:
            type: array
            items: {type: number, minimum: 0, maximum: 90}
            minItems: 2
            maxItems: 2
            default: [10.0, 15.0]
            description: slope (of the surface smoothed over slope_window_m) crossed / not crossed
          step_m:
            type: array
            items: {type: number, minimum: 0}
            minItems: 2
            maxItems: 2
            default: [0.05, 0.08]
            description: step height (height range within step_window_m) crossed / not crossed
          slope_window_m: {type: number, exclusiveMinimum: 0, default: 0.5, description: "the slope is that of the surface smoothed over a square this wide (about the body: over a few centimetres a small step is a steep slope)"}
          step_window_m: {type: number, exclusiveMinimum: 0, default: 0.1, description: the step is the height range within a square this wide}
          footprint_m: {type: number, exclusiveMinimum: 0, default: 0.53, description: worst slope and step over a disc of this diameter around the pose (the measured body length)}
      truth:
        type: object
        additionalProperties: false
        default: {}
        description: "maps measured in the simulator (method truth): at every stride_m and each of `headings` headings Krock is dropped and walks for advancement.window_s; probability 1 if it advanced more than the patches' threshold, else 0"
        properties:
          stride_m: {type: number, exclusiveMinimum: 0, default: 0.5}
          headings: {type: integer, minimum: 1, default: 8}
      figure_pair: {type: integer, minimum: 0, default: 0, description: the pair drawn in the GIF of a walk (network method, first plan map)}
      gif_fps: {type: number, exclusiveMinimum: 0, maximum: 25, default: 4.0, description: frames per simulated second of the GIF}
