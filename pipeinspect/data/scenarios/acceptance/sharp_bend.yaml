# Acceptance flight of `pipeinspect verify`: a pipe bending 100 deg (the inspection turns about at
# the corner), its second leg buried for 15 m just past the bend (the local search finds it on),
# 0.5 % navigation drift. Short (about 3,000 s).
name: acceptance-sharp-bend
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: constant, depth: 25.0}
pipelines:
  - name: pipe
    points: [[100.0, 50.0], [250.0, 150.0], [100.0, 210.0]]
    diameter: 0.5
    buried: [{start: 190.0, end: 205.0, burial: 1.0}]
survey_area: {north: 0.0, east: 0.0, bearing: 0.0, length: 320.0, width: 300.0}
current: {north: -0.05, east: 0.08}
vehicle:
  start: [0.0, 0.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.005, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 7200.0, pipelines: first}
