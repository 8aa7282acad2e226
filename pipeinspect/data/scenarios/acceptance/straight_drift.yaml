# Acceptance flight of `pipeinspect verify`: a straight 300 m pipe crossed at 60 deg by the survey
# rows, a 20 m buried stretch, 1 % navigation drift and a cross current. Short (about 3,000 s).
name: acceptance-straight-drift
origin: {lat: 41.1850, lon: -8.7062}
seabed: {kind: constant, depth: 25.0}
pipelines:
  - name: pipe
    points: [[120.0, 20.0], [270.0, 280.0]]
    diameter: 0.5
    buried: [{start: 140.0, end: 160.0, burial: 1.0}]
survey_area: {north: 0.0, east: 0.0, bearing: 0.0, length: 350.0, width: 320.0}
current: {north: 0.10, east: -0.12}
vehicle:
  start: [0.0, 0.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.01, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 7200.0, pipelines: first}
