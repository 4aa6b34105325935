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
  probe:
    type: object
    additionalProperties: false
    default: {}
    description: >
      The simulator against the network on hand-made terrain (docs/explain.md): maps of
      the probe family lay out cells, each one obstacle at a known distance ahead of a known
      start pose; the simulator walks each cell and the model predicts it
    properties:
      maps:
        type: array
        items: {type: string}
        default: ["probe_*"]
        description: glob patterns over map names (maps of family probe); [] runs no probe
      seeds:
        type: array
        items: {type: integer, minimum: 0}
        minItems: 1
        uniqueItems: true
        default: [0, 1, 2]
        description: one simulation job per probe map and seed, walking every cell once; episodes per cell = the number of seeds
      episode_s:
        type: number
        exclusiveMinimum: 0
        default: 5.0
        description: simulated seconds per probe episode; must reach the end of the window that starts at the steady start
      jitter_m: {type: number, minimum: 0, default: 0.02, description: seeded uniform jitter of each spawn's x and y (m)}
      jitter_deg: {type: number, minimum: 0, default: 3.0, description: seeded uniform jitter of each spawn's yaw (deg)}
  explain:
    type: object
    additionalProperties: false
    default: {}
    description: Grad-CAM galleries of the selected model on the test maps (docs/explain.md)
    properties:
      per_group: {type: integer, minimum: 1, default: 12, description: samples shown per group (confident traversable, confident not traversable, false positives, false negatives)}
      confident:
        type: number
        exclusiveMinimum: 0.5
        exclusiveMaximum: 1
        default: 0.9
        description: a correct prediction is confident when its probability is at least this (traversable) or at most 1 - this (not traversable)
      seed: {type: integer, minimum: 0, default: 0, description: seeds which samples each group shows}
