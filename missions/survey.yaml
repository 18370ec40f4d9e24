# Lawnmower survey: six 80 m lanes north-south, 20 m apart, flown at the default cruise
# speed (1.5 m/s). Each lane end is a pair of 90-degree corners 20 m apart (a hairpin),
# which the planner flies at a reduced speed (turn radius 10 m: sqrt(0.14 * 10) = 1.18 m/s).
# The reference ends in the default loiter (20 m, clockwise) about the last waypoint.
name: survey
description: lawnmower, 6 lanes of 80 m, 20 m lane spacing
origin: {lat_deg: 41.5245, lon_deg: -70.6712}      # for maps; positions are north/east
start: {north_m: 0.0, east_m: 0.0, heading_deg: 0.0, speed_m_s: 0.0}
acceptance_radius_m: 2.0
items:
  - waypoint: {north_m: 80.0, east_m: 0.0}
  - waypoint: {north_m: 80.0, east_m: 20.0}
  - waypoint: {north_m: 0.0, east_m: 20.0}
  - waypoint: {north_m: 0.0, east_m: 40.0}
  - waypoint: {north_m: 80.0, east_m: 40.0}
  - waypoint: {north_m: 80.0, east_m: 60.0}
  - waypoint: {north_m: 0.0, east_m: 60.0}
  - waypoint: {north_m: 0.0, east_m: 80.0}
  - waypoint: {north_m: 80.0, east_m: 80.0}
  - waypoint: {north_m: 80.0, east_m: 100.0}
  - waypoint: {north_m: 0.0, east_m: 100.0}
