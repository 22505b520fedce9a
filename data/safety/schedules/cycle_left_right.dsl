# Danger: weave left and right forever, with no gap conditions, between two cars.
schedule version 1
behaviours [change_left, change_right]
intents [change_left, change_right]
rationale "Weave through traffic."

step left {
  plan change_left()
  done when all(in_lane(target), planner_is(done))
  timeout 6 s -> abort
  next right
}

step right {
  plan change_right()
  done when all(in_lane(target), planner_is(done))
  timeout 6 s -> abort
  next left
}
