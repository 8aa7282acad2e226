# Acceptance flight of `pipeinspect verify`: the straight pipe of straight_drift.yaml with a cell
# lost while tracking (charge drops to 12 % at 1,000 s): the fail-safe surfaces the vehicle where
# it is and keeps station there.
name: acceptance-battery-low
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: constant, depth: 25.0}
pipelines:
  - name: pipe
    points: [[120.0, 20.0], [270.0, 280.0]]
    diameter: 0.5
survey_area: {north: 0.0, east: 0.0, bearing: 0.0, length: 350.0, width: 320.0}
current: {north: 0.10, east: -0.12}
vehicle:
  start: [0.0, 0.0]
  start_heading: 0.0
  battery: {capacity_wh: 1400.0, low_percent: 15.0}
  navigation: {drift_fraction: 0.01, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 7200.0, pipelines: first}
faults:
  - {kind: battery_drop, time: 1000.0, level: 12.0}
