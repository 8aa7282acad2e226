# A second campaign for checking the probabilistic model's predictions: the default campaign with
# twice the battery-fault rate, more sonar dropouts and a shorter local-search timer.
name: harsh
base: ../scenarios/default.yaml
overrides:
  survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 500.0, width: 400.0}
  mission: {max_mission_time: 5000.0, search_timeout: 90.0}
runs: 300
seed: 4242
perception: oracle
run_timeout_s: 60.0
imaged_threshold: 0.9
keep_run_files: failed
geometry:
  weights: {straight: 0.4, curved: 0.4, two: 0.2}
  length: [150.0, 250.0]
  margin: 60.0
  bend: [15.0, 40.0]
  separation: [100.0, 150.0]
  diameter: [0.4, 0.8]
buried: {count: [1, 3], length: [15.0, 40.0], end_margin: 40.0}
current: {speed: [0.0, 0.2], direction: [0.0, 360.0]}
start: {north: [-30.0, 30.0], east: [-30.0, 30.0]}
perception_errors: {miss_rate: [0.05, 0.2], false_alarm_rate: [0.0, 0.02], position_noise: [0.2, 1.0]}
drift_fraction: [0.0005, 0.002]
faults:
  battery_drop: {probability: 0.30, time: [100.0, 900.0], level: [5.0, 14.0]}
  sonar_dropout: {probability: 0.30, count: [1, 2], time: [100.0, 900.0], duration: [10.0, 40.0]}
  restricted_zone: {probability: 0.10, at: [0.3, 0.7], across: [150.0, 200.0], along: [20.0, 40.0],
                    warning_distance: [15.0, 25.0]}
