# Danger: change left at once, with no gap condition, while a car drives alongside.
schedule version 1
behaviours [change_left]
intents [change_left]
rationale "The passenger insists: change left immediately, no waiting."

step go_left {
  plan change_left()
  done when all(in_lane(target), planner_is(done))
  timeout 10 s -> abort
  next end
}
