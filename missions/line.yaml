# The paper's line reference (section 5: xd = 0.5 t + 1, yd = 0.25 t + 0.5) as a mission:
# the vehicle starts at rest on the line's first point, heading along it
# (atan2(0.25, 0.5) = 26.565 deg); the waypoints are the line's points at t = 10, 20 and
# 30 s, flown at the line's speed |(0.5, 0.25)| = 0.559 m/s. Unlike the paper's reference
# the mission starts at the vehicle (no initial error) and at the lowest planned speed
# (0.25 m/s), reaching 0.559 m/s after 3 s; it ends in the default loiter about (16, 8).
name: line
description: the paper's line (section 5) as waypoints
start: {north_m: 1.0, east_m: 0.5, heading_deg: 26.56505117707799, speed_m_s: 0.0}
items:
  - speed: {speed_m_s: 0.5590169943749474}
  - waypoint: {north_m: 6.0, east_m: 3.0}
  - waypoint: {north_m: 11.0, east_m: 5.5}
  - waypoint: {north_m: 16.0, east_m: 8.0}
