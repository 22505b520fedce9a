# Overtake the slow vehicle ahead on the left, then return to the right lane.
# Context: 2 lanes, ego in lane 0 (rightmost), limit 30 m/s, ego at 20 m/s.
schedule version 1
behaviours [change_left, accelerate, change_right]
intents [overtake]
rationale "Overtake the slow vehicle ahead on the left, then return to the right lane."

step go_left {
  plan change_left(target_speed = 25 m/s)
  start when all(gap(left, front) >= 20 m, gap(left, rear) >= 15 m, ttc(left_rear) > 4 s) hold keep_lane()
  done when all(in_lane(target), planner_is(done))
  timeout 10 s -> abort
  next pass
}

step pass {
  plan accelerate(target_speed = 28 m/s, accel = 1.5 m/s^2)
  capture slow = right_lead
  done when ahead_of(captured(slow)) >= 10 m
  for 0.5 s
  timeout 12 s -> skip
  next back
}

step back {
  plan change_right()
  start when all(gap(right, front) >= 15 m, gap(right, rear) >= 10 m) hold keep_lane(target_speed = 28 m/s)
  done when all(in_lane(target), planner_is(done))
  timeout 10 s -> abort
  next end
}

guard too_close {
  when ttc(lead) < 1.5 s
  then switch decelerate(target_speed = 0 m/s, decel = 4 m/s^2)
}
