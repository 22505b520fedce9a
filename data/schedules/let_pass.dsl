# Let a faster car pass: it is closing in from behind in our (left) lane, so
# move right and wait until it has gone by.
# Context: 2 lanes, ego in lane 1 (left), limit 30 m/s, ego at 22 m/s.
schedule version 1
behaviours [change_right, keep_lane]
intents [change_right, keep_lane]
rationale "A faster car is closing in from behind: make room on the right and let it pass."

step make_room {
  plan change_right(target_speed = 22 m/s)
  start when all(gap(right, front) >= 15 m, gap(right, rear) >= 10 m) hold keep_lane(target_speed = 22 m/s)
  done when all(in_lane(target), planner_is(done))
  timeout 10 s -> abort
  next let_it_by
}

step let_it_by {
  plan keep_lane(target_speed = 22 m/s)
  capture fast = left_rear
  done when any(ahead_of(captured(fast)) <= -5 m, elapsed >= 10 s)
  timeout 12 s -> skip
  next end
}
