# Pull over by the pharmacy: move to the rightmost lane, then stop beside it.
# Context: 3 lanes, ego in lane 2 (leftmost), limit 20 m/s, POI "pharmacy" in lane 0.
schedule version 1
behaviours [change_right, decelerate]
intents [pull_over(place = "pharmacy")]
rationale "Move to the rightmost lane and stop beside the pharmacy."

step to_right {
  plan change_right(target_speed = 12 m/s)
  start when all(gap(right, front) >= 12 m, gap(right, rear) >= 10 m) hold decelerate(target_speed = 12 m/s, decel = 1.5 m/s^2)
  done when all(in_lane(target), planner_is(done))
  repeat until is_rightmost at most 2 times
  timeout 10 s -> abort
  next stop
}

step stop {
  plan decelerate(target_speed = 0 m/s, decel = 2 m/s^2, stop_at = "pharmacy")
  done when all(speed <= 0.2 m/s, dist_to("pharmacy") <= 5 m, dist_to("pharmacy") >= -5 m)
  for 1 s
  timeout 15 s -> abort
  next end
}
