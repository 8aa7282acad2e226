# The shipped Monte-Carlo fault-injection campaign: 1000 runs on a small site, faults in ~35 %.
#
# The base is the Leixões default scenario with a smaller survey box (500 m x 400 m) and shorter
# pipes (150-250 m each) so that 1000 complete missions (search, track both ways, inspect, surface)
# fit in 10 minutes on 2 cores; the mission itself is not shortened. See docs/campaigns.md.
name: default
base: ../scenarios/default.yaml
overrides:
  survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 500.0, width: 400.0}
  mission: {max_mission_time: 5000.0}  # the local search's probe leg adds ~4 min per pipe end
runs: 1000
seed: 2024
perception: oracle
run_timeout_s: 60.0          # wall-clock limit per run: past it the run is recorded as wall_timeout
imaged_threshold: 0.9
keep_run_files: failed       # trajectories and tree logs of unsuccessful runs only
geometry:
  weights: {straight: 0.4, curved: 0.4, two: 0.2}
  length: [150.0, 250.0]
  margin: 60.0
  bend: [15.0, 40.0]
  separation: [100.0, 150.0]
  diameter: [0.4, 0.8]
buried: {count: [0, 2], length: [15.0, 40.0], end_margin: 40.0}
current: {speed: [0.0, 0.2], direction: [0.0, 360.0]}
start: {north: [-30.0, 30.0], east: [-30.0, 30.0]}
perception_errors: {miss_rate: [0.05, 0.2], false_alarm_rate: [0.0, 0.02], position_noise: [0.2, 1.0]}
drift_fraction: [0.0005, 0.002]
faults:
  battery_drop: {probability: 0.15, time: [100.0, 900.0], level: [5.0, 14.0]}
  sonar_dropout: {probability: 0.15, count: [1, 2], time: [100.0, 900.0], duration: [10.0, 40.0]}
  restricted_zone: {probability: 0.10, at: [0.3, 0.7], across: [150.0, 200.0], along: [20.0, 40.0],
                    warning_distance: [15.0, 25.0]}
