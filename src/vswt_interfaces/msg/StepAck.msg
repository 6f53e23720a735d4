# Lockstep handshake: every node of the graph reports on /vswt/step_ack (READY on /vswt/ready).
uint8 READY=0        # the node is up and its subscriptions are matched (step is unused)
uint8 STEP_DONE=1    # the node has finished step `step`
uint8 FAULT=2        # the node cannot go on; `error` says why and the run stops
uint8 RUN_END=3      # from the clock on /vswt/run_end: the run is over (`error` empty if completed)
std_msgs/Header header   # stamp: simulation time of the step
uint8 kind
uint64 step              # step index k, counted from 0
string node              # node name
string[] topics          # topics the node published during this step
uint32[] counts          # messages published on each of those topics during this step
string error             # empty unless kind == FAULT: a one-line reason
