# Wait for a safe gap on the right, then change right.
# Context: 2 lanes, ego in lane 1 (left), limit 30 m/s.
schedule version 1
behaviours [change_right]
intents [change_right]
rationale "Keep lane with a longer headway until the right lane has a safe gap, then change right."

step merge_right {
  plan change_right()
  start when all(gap(right, front) >= 25 m, gap(right, rear) >= 20 m, ttc(right_rear) > 5 s) hold keep_lane(headway = 2 s)
  done when all(in_lane(target), planner_is(done))
  for 0.5 s
  timeout 14 s -> abort
  next end
}
