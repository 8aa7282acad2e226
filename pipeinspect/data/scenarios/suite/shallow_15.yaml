# 15 m of water in the German Bight: the survey runs at 7 m depth (8 m altitude), close under
# the surface; sand waves and a fast-moving bed.
name: suite-shallow-15
origin: {lat: 54.0500, lon: 8.0500}
seabed: {kind: slope, depth: 15.0, slope_north: 0.001, sand_ripple_wavelength: 2.0, sand_ripple_height: 0.08}
pipelines:
  - name: landfall
    points: [[200.0, -50.0], [730.0, 230.0]]
    diameter: 0.5
    buried:
      - {start: 250.0, end: 285.0, burial: 1.0}
survey_area: {north: 0.0, east: -200.0, bearing: 0.0, length: 1000.0, width: 800.0}
current: {north: 0.15, east: 0.05}
vehicle:
  start: [0.0, -180.0]
  start_heading: 0.0
  navigation: {drift_fraction: 0.001, random_walk: 0.01, gps_sigma: 1.0}
mission: {survey_hstep: 80.0, max_mission_time: 28800.0, pipelines: first}   # one known pipe: inspect it, then home
