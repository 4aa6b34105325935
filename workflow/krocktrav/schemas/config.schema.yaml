$schema: "https://json-schema.org/draft/2020-12/schema"
title: krocktrav study configuration
description: >
  Every key of config.yaml. Unknown keys, wrong types and out-of-range values stop the
  run before any job starts (krocktrav.config.validate). Defaults are filled in here.
type: object
additionalProperties: false
required: [maps]
$defs:
  model:
    description: a model of the registry (krocktrav.learn.models.REGISTRY and the baseline hog_rf; a test keeps them equal)
    type: string
    enum: [cnn, microresnet3, microresnet3_se, microresnet7, microresnet7_se, onepass, hog_rf]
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
    description: "folder for every output: not the project folder, not above it, not in or around a source folder (workflow/, tests/, maps_dir, ...; krocktrav.config.SOURCE_DIRS), so that outputs never mix with sources"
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
      apply:
        type: array
        items: {type: string}
        default: []
        description: "maps that only get traversability maps (travmap): terrain and maps, no simulation, no ground truth; each pattern must match a map"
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
        items: {type: integer, minimum: 0, maximum: 4294967295}
        minItems: 1
        maxItems: 1000
        uniqueItems: true
        default: [0]
        description: one simulation job per map and seed (at most 1000 seeds, seeds below 2^32 as numpy takes them)
      calibration_seeds:
        type: array
        items: {type: integer, minimum: 0, maximum: 4294967295}
        minItems: 1
        maxItems: 1000
        uniqueItems: true
        default: [0]
      test_seeds:
        type: [array, object, "null"]
        items: {type: integer, minimum: 0, maximum: 4294967295}
        minItems: 1
        maxItems: 1000
        uniqueItems: true
        additionalProperties:
          type: array
          items: {type: integer, minimum: 0, maximum: 4294967295}
          minItems: 1
          maxItems: 1000
          uniqueItems: true
        default: null
        description: >
          seeds of the test maps (one job each): a list for every test map, or a mapping
          from test map name to its list (a test map it does not name has seeds); null =
          the same as seeds. Test maps need more runs than training maps: a test AUC's 95%
          bootstrap interval over runs narrows as 1 / sqrt(runs); `krocktrav
          size-test-sets` writes the mapping that sizes each map's interval (docs/patches.md,
          "Test sets sized to rank")
      episodes_per_job: {type: integer, minimum: 1, maximum: 10000, default: 10, description: "at most 10000: a job of 1e4 10 s episodes is already hours of simulation"}
      episode_s: {type: number, exclusiveMinimum: 0, maximum: 3600, default: 10.0, description: "simulated seconds per episode (at most an hour: the log of one episode grows with it)"}
      pose_rate_hz: {type: number, minimum: 1, maximum: 240, default: 50, description: "poses logged per simulated second: at least 1 (a window needs poses), at most the 240 Hz physics step"}
      spawn: {type: string, enum: [random, flat], default: random, description: "where episodes start on maps whose spec sets no spawn: random (anywhere) or flat (flat ground only)"}
      drop_height_m: {type: number, minimum: 0, maximum: 1, default: 0.05}
      settle_s: {type: number, minimum: 0, maximum: 60, default: 1.0, description: "simulated seconds standing still after the drop (at most a minute: it settles in under 1 s)"}
      edge_margin_m: {type: number, minimum: 0, maximum: 100, default: 0.44, description: "an episode ends (censored) when the robot comes closer than this to the map edge (at most 100 m, larger than any map)"}
      spawn_margin_m:
        type: number
        minimum: 0
        maximum: 100
        default: 1.2
        description: >
          (at most 100 m, larger than any map) spawns keep this far from the map edge: about the patch's reach from the pose
          (the flat footprint's sqrt(0.92^2 + 0.72^2) = 1.17 m), so that most patches, which
          may not leave the map (patches.max_outside_fraction), are on the map from an
          episode's start; the terrain footprint's corners reach farther (1.3 m), and the
          patches that leave the map are dropped and counted (geometry.json skipped.patch_off_map)
      max_tilt_rad:
        type: number
        exclusiveMinimum: 0
        maximum: 3.1416
        default: 1.57
        description: >
          an episode ends as flipped when the body's up axis tilts more than this from world
          z, by pitch or roll (1.57: past vertical; on the maps no episode came back from
          beyond 1.57 rad, one came back from 1.56)
  second_round:
    type: object
    additionalProperties: false
    default: {}
    description: >
      a second campaign round on the training maps (active sampling, docs/learning.md,
      "A second round where the model is uncertain"): more simulation seeds whose spawns are
      drawn at random, as a first round's, or where a first-round model is uncertain
    properties:
      seeds:
        type: array
        items: {type: integer, minimum: 0, maximum: 4294967295}
        maxItems: 1000
        uniqueItems: true
        default: []
        description: "simulation seeds of the training maps beyond simulation.seeds (one job each); [] = no second round"
      spawn: {type: string, enum: [random, uncertain], default: uncertain, description: "random: spawns as simulation.spawn; uncertain: where the first-round model (model) is most uncertain about the first metres ahead"}
      model:
        type: [string, "null"]
        default: null
        description: >
          spawn uncertain: the first round's model file (a model.pt of a study without
          these seeds, relative to the working folder); its traversability maps of each
          training map say where it is uncertain
      top_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.2, description: "spawn uncertain: spawns are drawn uniformly among this share of a map's poses (place and heading) with the highest uncertainty"}
      ahead_m: {type: number, minimum: 0, maximum: 100, default: 1.0, description: "spawn uncertain: a pose's uncertainty is the mean binary entropy of the model's probability over the straight line this far ahead of it (the first steps the episode walks)"}
  cleaning:
    type: object
    additionalProperties: false
    default: {}
    properties:
      drop_first_s: {type: number, minimum: 0, maximum: 3600, default: 1.0, description: "simulated seconds dropped at each episode start (settle; the walk starts here); at most an episode's longest"}
      steady_tolerance:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.05
        description: >
          windows start once the gait is steady: on the calibration map, the first time
          after which every stride's speed stays within this fraction of the steady speed
          (calibration.json steady_start_s); earlier rows are dropped as ramp_in
      max_tilt_rad:
        type: number
        exclusiveMinimum: 0
        maximum: 3.1416
        default: 1.57
        description: >
          a flip: the body's up axis tilted more than this from world z (or the simulator
          ended the episode as flipped); rows from the first flip on are dropped and windows
          reaching it are kept as failures (not traversable)
      edge_margin_m: {type: number, minimum: 0, maximum: 100, default: 0.44, description: "rows from the first pose this close to the map edge are dropped (censored, not a failure); at most 100 m, larger than any map"}
  advancement:
    type: object
    additionalProperties: false
    default: {}
    properties:
      window_s: {type: number, exclusiveMinimum: 0, maximum: 3600, default: 2.0, description: "simulated seconds (shorter than an episode's walking time, checked)"}
  footprint:
    type: object
    additionalProperties: false
    default: {}
    description: >
      the body's reach over the label's window on the training maps, rebuilt from the
      logged joints (krocktrav.data.footprint): the patch covers this quantile of it
      where it reaches farther than the flat-ground footprint (docs/patches.md)
    properties:
      quantile: {type: [number, "null"], minimum: 0.5, maximum: 1, default: 0.99, description: "share of the measured windows the patch covers (null: the flat-ground footprint only)"}
      samples_per_map: {type: integer, minimum: 1, maximum: 100000, default: 150, description: "windows measured per training map (seeded)"}
      every_s: {type: number, exclusiveMinimum: 0, maximum: 10, default: 0.1, description: "simulated seconds between the states measured in a window"}
      seed: {type: integer, minimum: 0, default: 0}
  patches:
    type: object
    additionalProperties: false
    default: {}
    properties:
      rate_hz: {type: number, exclusiveMinimum: 0, maximum: 240, default: 10, description: "poses per simulated second kept as samples (at most the 240 Hz physics step)"}
      threshold_m:
        type: [number, "null"]
        minimum: -100
        maximum: 100
        default: null
        description: traversable iff advancement > threshold; null derives it from calibration (within 100 m, more than any window's advancement)
      threshold_fraction:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.28
        description: threshold = fraction x calibrated flat-ground advancement (0.20 m of 0.71 m in the reference)
      fill_m: {type: number, minimum: -100, maximum: 100, default: 0.0, description: "height (relative to the pose) given to pixels outside the map (within 100 m: a taller cliff says nothing more)"}
      resolution_m: {type: number, minimum: 0.005, maximum: 0.5, default: 0.02, description: "patch pixel size; maps of any resolution are resampled to it (bilinear); pixels = extent / resolution. At least 5 mm: a patch's size grows as 1 / resolution^2 (16x the 2 cm default's already); at most 0.5 m (a patch of a few pixels)"}
      max_outside_fraction:
        type: number
        minimum: 0
        maximum: 1
        default: 0.0
        description: >
          samples whose patch has a larger share of pixels off the map are dropped and
          counted (patch_off_map). Default 0: a patch is never given off-map pixels (fill_m
          would be a cliff or ledge that is not there); 1 keeps all, filled with fill_m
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
      seed: {type: integer, minimum: 0, maximum: 4294967295, default: 0, description: seeds which runs are held out and the card's gallery picks}
  train:
    type: object
    additionalProperties: false
    default: {}
    description: >
      Training defaults; `sweep` lists grids whose points override them (one Snakemake job
      per point). Selection is on validation only (docs/formats.md, models/).
    properties:
      epochs: {type: integer, minimum: 1, maximum: 1000, default: 4, description: "epochs of the one-cycle phase (the thesis: 5); at most 1000 (days of CPU)"}
      tail_epochs: {type: integer, minimum: 0, maximum: 1000, default: 1, description: "epochs at the low rate after the cycle (the thesis: 5); at most 1000"}
      tail_lr_factor: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.01, description: "tail rate = lr x this (the thesis: 1e-3 -> 1e-5)"}
      batch_size: {type: integer, minimum: 1, maximum: 65536, default: 128, description: "at most 65536 (a batch of 65 px patches is then 1 GB)"}
      lr: {type: number, exclusiveMinimum: 0, maximum: 10, default: 0.001, description: "peak learning rate of the cycle (AdamW); at most 10 (beyond, training diverges)"}
      weight_decay: {type: number, minimum: 0, maximum: 10, default: 0.0001, description: "AdamW's decoupled weight decay (at most 10)"}
      seed: {type: integer, minimum: 0, maximum: 4294967295, default: 0}
      patience:
        type: [integer, "null"]
        minimum: 1
        maximum: 1000
        default: 3
        description: stop after this many epochs without a better validation AUC (null never stops early); the best epoch's weights are kept
      augment:
        type: object
        additionalProperties: false
        default: {}
        description: label-independent augmentation of training patches
        properties:
          mirror: {type: boolean, default: true, description: "mirror half the patches left-right (the robot is symmetric)"}
          noise_m: {type: number, minimum: 0, maximum: 1, default: 0.0, description: "standard deviation of Gaussian height noise added per pixel (m); 0 = off"}
          dropout_p: {type: number, minimum: 0, maximum: 1, default: 0.0, description: "share of patches given one coarse-dropout square (set to the pose's height); 0 = off"}
          dropout_px: {type: integer, minimum: 1, maximum: 1000, default: 12, description: "side of the coarse-dropout square (px)"}
      baseline:
        type: object
        additionalProperties: false
        default: {}
        description: the feature baseline hog_rf (HOG + random forest, the wheeled-robot paper's)
        properties:
          trees: {type: integer, minimum: 1, maximum: 10000, default: 60, description: "trees of the random forest (the paper: 10); at most 10000"}
          min_samples_leaf: {type: integer, minimum: 1, maximum: 1000000, default: 2}
          cell_px: {type: integer, minimum: 2, maximum: 1000, default: 16, description: "HOG cell side (px); 2x2-cell blocks; 65 px patches: 4x4 cells, 324 features"}
          orientations: {type: integer, minimum: 2, maximum: 360, default: 9}
      threads: {type: integer, minimum: 1, maximum: 1024, default: 1, description: "CPU threads per training job (at most 1024): one thread per job, jobs side by side, uses 2 cores better than 2 threads per job and never collapses when cores are shared"}
      device: {type: string, enum: [auto, cpu, cuda], default: auto, description: "auto: the GPU when one is present, else the CPU (deterministic there)"}
      sweep:
        type: array
        minItems: 1
        maxItems: 100
        default: [{model: [microresnet7_se], seed: [0]}]
        description: >
          Grids of hyperparameters: each is the product of its lists (order: model, lr,
          seed, then the rest), the sweep is the grids one after the other; point i is job
          models/p<i>. Keys not given take the values above. Points that are the same
          configuration (the baseline ignores the network keys) count once.
        items:
          type: object
          additionalProperties: false
          required: [model, seed]
          properties:
            model: {type: array, minItems: 1, items: {$ref: "#/$defs/model"}}
            lr: {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0, maximum: 10}}
            seed: {type: array, minItems: 1, items: {type: integer, minimum: 0, maximum: 4294967295}}
            epochs: {type: array, minItems: 1, items: {type: integer, minimum: 1, maximum: 1000}}
            tail_epochs: {type: array, minItems: 1, items: {type: integer, minimum: 0, maximum: 1000}}
            batch_size: {type: array, minItems: 1, items: {type: integer, minimum: 1, maximum: 65536}}
            weight_decay: {type: array, minItems: 1, items: {type: number, minimum: 0, maximum: 10}}
      learning_curve:
        type: object
        additionalProperties: false
        default: {}
        description: the selected configuration retrained on shares of the training runs (by run, seeded); 1.0 is the selected model itself
        properties:
          fractions:
            type: array
            items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
            uniqueItems: true
            default: [0.1, 0.3]
            description: shares of the training runs; [] = no learning curve
          seed: {type: integer, minimum: 0, maximum: 4294967295, default: 0, description: "seeds which runs are kept"}
      ensemble:
        type: object
        additionalProperties: false
        default: {}
        description: "the configuration of the maps' model (travmap.model where it is this study's, else the selected one) retrained with the seeds seed + 1 .. seed + members - 1 (models ens1, ens2, ...); evaluation scores the members' mean probability and their spread, and the traversability maps carry the spread (docs/learning.md)"
        properties:
          members: {type: integer, minimum: 1, maximum: 32, default: 3, description: "models in the ensemble, the maps' model included (each more member is one more training, evaluation and map per test map); 1 = no ensemble"}
  travmap:
    type: object
    additionalProperties: false
    default: {}
    description: oriented traversability maps of every test and apply map (docs/travmap.md)
    properties:
      headings: {type: integer, minimum: 1, maximum: 360, default: 32, description: "headings 2 pi k / K, k = 0..K-1 (yaw 0 along +x, counter-clockwise); at most 360 (one a degree: the maps' size and time grow with it)"}
      stride_px: {type: integer, minimum: 1, maximum: 10000, default: 5, description: grid spacing in map samples (5 = 10 cm at 2 cm/px)}
      model:
        type: string
        minLength: 1
        default: selected
        description: "'selected' (this study's selected model, models/selected/model.pt), a model name of the sweep (its first sweep point, e.g. 'onepass'), 'p<i>' (this study's sweep point i, e.g. the one-pass model: its maps cost seconds where other models' cost minutes), or a model file (model.pt) of another study, relative to the working directory"
  mlflow:
    type: object
    additionalProperties: false
    default: {}
    properties:
      experiment: {type: string, minLength: 1, default: krock-traversability}
      tracking_uri:
        type: [string, "null"]
        default: null
        description: "null = a SQLite store at <results>/mlflow.db (artifacts in <results>/mlartifacts); or a tracking server's http(s):// URI (docs/cluster.md)"
      registered_model: {type: string, minLength: 1, default: krock-traversability, description: "name under which the selected model is registered in the model registry"}
      timeout_s: {type: number, exclusiveMinimum: 0, maximum: 30, default: 10, description: "seconds a tracking server may take to answer before the job stops with an error naming it"}
  evaluation:
    type: object
    additionalProperties: false
    default: {}
    description: evaluation of every model of the sweep on each test map (one job per map)
    properties:
      threads: {type: integer, minimum: 1, maximum: 1024, default: 1, description: "CPU threads per evaluation job (one job per test map); at most 1024"}
      bootstrap: {type: integer, minimum: 50, maximum: 100000, default: 1000, description: "resamples of whole runs for the 95% intervals; at most 100000 (the interval's ends are stable long before; each resample re-scores every model)"}
      threshold: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.5, description: "calibrated probability above which a patch is called traversable (accuracy, precision, recall, F1, confusion matrix)"}
  oracle:
    type: object
    additionalProperties: false
    default: {}
    description: >
      The simulator's own ceiling on each test map (data.oracle, learn.ceiling): a seeded
      sample of the map's labelled poses, each re-simulated `repeats` times by the
      dropped-robot protocol with jitter and a random gait phase; the leave-one-out mean of
      the other repeats predicts each repeat (the oracle), beside the network on the same
      labels
    properties:
      poses_per_map: {type: integer, minimum: 0, maximum: 100000, default: 32, description: "poses re-simulated per test map (half of each campaign label where the map has them); 0: no oracle stage"}
      repeats: {type: integer, minimum: 2, maximum: 1000, default: 5, description: "re-simulations of each pose (the oracle of one repeat is the mean of the others: at least 2)"}
      jitter_m: {type: number, minimum: 0, maximum: 0.5, default: 0.02, description: "uniform jitter of x and y, up to this (m)"}
      jitter_deg: {type: number, minimum: 0, maximum: 45, default: 3.0, description: "uniform jitter of the heading, up to this (deg)"}
      seed: {type: integer, minimum: 0, default: 0, description: "seed of the pose sample, the jitter and the gait phases (with the map's name)"}
      replay_episodes: {type: integer, minimum: 1, maximum: 100000, default: 25, description: "walking: poses are drawn from each simulation job's first this many episodes (the replay walks every episode before a pose's: fewer is cheaper, the episodes are independent spawns)"}
      phase_strides: {type: number, minimum: 0, maximum: 0.5, default: 0.5, description: "walking: each repeat shifts the gait's clock by a uniform amount up to this many strides either way (0.5: a random phase, which a heightmap patch cannot see; 0.1 keeps near the campaign's own)"}
      protocol: {enum: [walking, dropped], default: walking, description: "walking: the campaign's run replayed to the pose and walked on from there (data.oracle); dropped: Krock dropped at the pose as nav.truth_maps does (another label: the window starts 0.2-0.7 m ahead, from a standing start)"}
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
        items: {type: integer, minimum: 0, maximum: 4294967295}
        minItems: 1
        maxItems: 1000
        uniqueItems: true
        default: [0, 1, 2]
        description: one simulation job per probe map and seed, walking every cell once; episodes per cell = the number of seeds
      episode_s:
        type: number
        exclusiveMinimum: 0
        maximum: 3600
        default: 5.0
        description: simulated seconds per probe episode (at most an hour); must reach the end of the window that starts at the steady start
      jitter_m: {type: number, minimum: 0, maximum: 1, default: 0.02, description: seeded uniform jitter of each spawn's x and y (m)}
      jitter_deg: {type: number, minimum: 0, maximum: 180, default: 3.0, description: seeded uniform jitter of each spawn's yaw (deg)}
  explain:
    type: object
    additionalProperties: false
    default: {}
    description: Grad-CAM galleries of the selected model on the test maps (docs/explain.md)
    properties:
      per_group: {type: integer, minimum: 1, maximum: 1000, default: 12, description: samples shown per group (confident traversable, confident not traversable, false positives, false negatives)}
      confident:
        type: number
        exclusiveMinimum: 0.5
        exclusiveMaximum: 1
        default: 0.9
        description: a correct prediction is confident when its probability is at least this (traversable) or at most 1 - this (not traversable)
      seed: {type: integer, minimum: 0, maximum: 4294967295, default: 0, description: seeds which samples each group shows}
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
        items: {enum: [network, network_open, straight, terrain, terrain_open, truth]}
        minItems: 1
        uniqueItems: true
        default: [network, network_open, terrain, terrain_open, straight]
        description: "network: plan on the model's oriented maps and replan every replan_s while walking (closed loop); network_open: the same maps, planned once (open loop: the gain of replanning is measured against it); terrain / terrain_open: a slope and step cost from the heightmap (no learning); truth: maps measured in the simulator, closed loop (the oracle; costly: plan.truth); straight: walk the straight line"
      min_success:
        description: "a plan predicted to succeed less often than this is refused (\"no path\", with the reason); auto: chosen per map kind on the training maps (plan.tune), never on the test maps"
        default: auto
        oneOf:
          - {const: auto}
          - {type: number, minimum: 0, maximum: 1}
      switch_margin: {type: number, minimum: 0, maximum: 1, default: 0.05, description: "closed loop: a replan replaces the plan being followed only if predicted to succeed at least this much more often (a new path costs the gait a turn on 2 m arcs: near ties it looped off the map)"}
      replan_s: {type: number, exclusiveMinimum: 0, maximum: 60, default: 2.0, description: "closed loop: simulated seconds between replans from the robot's pose (a replan with no acceptable plan ends the walk: gave_up)"}
      infeasible_walks:
        type: integer
        minimum: 1
        maximum: 100
        default: 3
        description: "a pair no walk reached is infeasible when at least this many walks (any method, refused plans walked for the record included) failed on it, else unknown"
      tune:
        type: object
        additionalProperties: false
        default: {}
        description: "the planner's parameters chosen on training maps: every cost variant's plans walked open loop; per map kind the success model (Platt scaling of the path probability), the threshold and the variant with the most right decisions (nav.tune)"
        properties:
          maps:
            type: array
            items: {type: string}
            default: ["train_*_01", "train_*_02"]
            description: glob patterns over the training maps (maps.train) to tune on
          pairs_per_map: {type: integer, minimum: 1, maximum: 200, default: 8, description: seeded start/goal pairs per tuning map}
          failure_m:
            type: array
            items: {type: number, minimum: 0, maximum: 10000}
            minItems: 1
            maxItems: 20
            uniqueItems: true
            default: [10.0, 40.0]
            description: the cost variants, cost.failure_m values (the rest of plan.cost as set)
          heading_tolerance_deg:
            type: array
            items: {type: number, minimum: 0, maximum: 90}
            minItems: 1
            maxItems: 10
            uniqueItems: true
            default: [0.0, 22.5]
            description: "cost.heading_tolerance_deg values, each with every failure_m (a kind whose maps are the same at every heading, terrain, walks the first only)"
          holdout: {type: boolean, default: true, description: "the network's maps of the tuning maps come from a model of the maps' configuration trained without them (models/holdout, rule holdout_model): on a map it trained on, the network is surer than on a new one, and a success model fitted there is optimistic on new maps. false: the maps' model itself (one training fewer). Only where travmap.model is this study's (selected or a sweep point): a model from elsewhere cannot be retrained"}
      pairs_per_map: {type: integer, minimum: 1, maximum: 1000, default: 2, description: "seeded start/goal pairs per map (at most 1000: each is a simulated walk per method)"}
      seed: {type: integer, minimum: 0, maximum: 4294967295, default: 0, description: seeds the start/goal pairs (with the map name)}
      min_distance_m: {type: number, exclusiveMinimum: 0, maximum: 1000, default: 3.0, description: "shortest straight-line distance between a pair's start and goal (at most max_distance_m, checked)"}
      max_distance_m: {type: number, exclusiveMinimum: 0, maximum: 1000, default: 6.0, description: "longest straight-line distance between a pair's start and goal (at most 1000 m, larger than any map)"}
      edge_margin_m: {type: number, minimum: 0, maximum: 100, default: 1.5, description: "starts and goals lie at least this far inside the map's edge (the model's patch reaches about 1.4 m from the pose: closer, some headings are unknown)"}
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
        default: 0.5
        description: "the first and last clear_m of a pair's straight line lie on ground whose terrain-only probability is at least this (0.5 = hard_below: ground the geometry does not call hard). At 0.9 the terrain cost's own confidence picked the starts and goals, and the maps where that cost is most wrong (ramps, slopes) got no pairs, nor train_rocks_01 tuning pairs: 0.5 is the largest of 0.9, 0.7, 0.5 that gives every tuning map its pairs"
      clear_m: {type: number, minimum: 0, maximum: 100, default: 1.0, description: "length of easy ground after the start and before the goal along the line (room to turn: the gait cannot turn in place)"}
      stride_px:
        type: integer
        minimum: 1
        maximum: 10000
        default: 5
        description: grid of the maps the plan stage makes itself (terrain, truth), in map samples; keep it equal to the traversability maps' stride so that every method plans on the same lattice
      headings:
        type: integer
        minimum: 4
        maximum: 360
        default: 32
        description: headings 2 pi k / K of the maps the plan stage makes itself (terrain, truth); keep it equal to the traversability maps'
      tolerance_m: {type: number, exclusiveMinimum: 0, maximum: 100, default: 0.3, description: a trial reaches the goal when the pose is this close to it; the planner's goal region has the same radius}
      time_limit_s: {type: number, exclusiveMinimum: 0, maximum: 3600, default: 60.0, description: "simulated seconds of walking per trial (after settling); at most an hour"}
      stuck_s: {type: number, exclusiveMinimum: 0, maximum: 3600, default: 5.0, description: a trial is stuck when the pose moved less than stuck_m over this many simulated seconds}
      stuck_m: {type: number, exclusiveMinimum: 0, maximum: 100, default: 0.15}
      lookahead_m: {type: number, exclusiveMinimum: 0, maximum: 100, default: 1.0, description: pure pursuit look-ahead along the path (shorter follows curves closer, longer sways less)}
      clearance_m: {type: number, minimum: 0, maximum: 100, default: 0.2, description: "the planner reads, per heading, the worst probability within this distance of a point (the robot follows a path within a few tenths of a metre: a plan must not graze a wall)"}
      turn_radius_m:
        type: number
        exclusiveMinimum: 0
        maximum: 100
        default: 2.5
        description: "tightest arc the planner uses (measured on flat ground: 1.8-2.1 m at the gait's largest stride difference, benchmarks/robot_turning.py)"
      step_m: {type: number, minimum: 0.01, maximum: 100, default: 0.5, description: "length of the planner's motion primitives (straight and arcs); at least 1 cm, as the search's nodes grow as 1 / step^2"}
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
          length: {type: number, minimum: 0, maximum: 1000000, default: 1.0, description: cost per metre walked}
          failure_m: {type: number, minimum: 0, maximum: 1000000, default: 20.0, description: "what a failure costs, in metres of walking: the detour worth taking to avoid a certain failure"}
          windows_per_m: {type: number, exclusiveMinimum: 0, maximum: 1000, default: 1.5, description: "independent traversability windows per metre (1.5: one per 0.67 m, the flat-ground advancement over the 2 s window): a path's success probability is prod p^(ds x windows_per_m)"}
          heading_tolerance_deg: {type: number, minimum: 0, maximum: 90, default: 22.5, description: "p is the worst within this angle of the heading too, in whole heading steps (rounded; 22.5 at 32 headings: two either side): the robot holds its heading only within some degrees (its body sways +-10 deg in a stride); 0: the heading's own"}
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
            items: {type: number, minimum: 0, maximum: 100}
            minItems: 2
            maxItems: 2
            default: [0.05, 0.08]
            description: step height (height range within step_window_m) crossed / not crossed
          slope_window_m: {type: number, exclusiveMinimum: 0, maximum: 100, default: 0.5, description: "the slope is that of the surface smoothed over a square this wide (about the body: over a few centimetres a small step is a steep slope)"}
          step_window_m: {type: number, exclusiveMinimum: 0, maximum: 100, default: 0.1, description: the step is the height range within a square this wide}
          footprint_m: {type: number, exclusiveMinimum: 0, maximum: 100, default: 0.53, description: worst slope and step over a disc of this diameter around the pose (the measured body length)}
      truth:
        type: object
        additionalProperties: false
        default: {}
        description: "maps measured in the simulator (method truth): at every stride_m and each of `headings` headings Krock is dropped and walks for advancement.window_s; probability 1 if it advanced more than the patches' threshold, else 0"
        properties:
          stride_m: {type: number, minimum: 0.01, maximum: 100, default: 0.5, description: "at least 1 cm: the drops grow as 1 / stride^2"}
          headings: {type: integer, minimum: 1, maximum: 360, default: 8, description: "at most 360 (one a degree)"}
      figure_pair: {type: integer, minimum: 0, maximum: 1000, default: 0, description: the pair drawn in the GIF of a walk (network method, first plan map)}
      gif_fps: {type: number, exclusiveMinimum: 0, maximum: 25, default: 4.0, description: frames per simulated second of the GIF}
