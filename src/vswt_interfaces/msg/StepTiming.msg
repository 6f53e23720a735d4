# The wall-clock timing of one step of a paced run (vswt run --realtime), on /vswt/step_timing.
# Published by the clock when step `step` has finished; recorded in the bag.
std_msgs/Header header   # stamp: simulation time t_k of the step
uint64 step              # step index k, counted from 0
float64 lateness_ms      # start minus deadline t0 + k T / factor (wall) [ms]
float64 duration_ms      # start to finish (the step's last message arrived) [ms]
bool overrun             # finished after the next step's deadline
