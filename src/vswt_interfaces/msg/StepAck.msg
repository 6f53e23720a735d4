# The run's own rare messages (never one per node per step: the data is the acknowledgement):
# a node's FAULT on /vswt/events, the recorder's progress on /vswt/recorder_ack, the clock's
# RUN_END on /vswt/run_end.
uint8 READY=0        # unused (readiness is judged from the ROS graph)
uint8 STEP_DONE=1    # recorder: `step` steps are recorded completely (a status adds topics/counts)
uint8 FAULT=2        # the node cannot go on; `error` says why and the run stops
uint8 RUN_END=3      # from the clock on /vswt/run_end: the run is over (`error` empty if completed)
std_msgs/Header header   # stamp: simulation time of the step
uint8 kind
uint64 step              # step index k, counted from 0 (recorder: steps recorded)
string node              # node name
string[] topics          # recorder status: the step topics
uint32[] counts          # recorder status: steps each of those topics holds from step 0
string error             # empty unless kind == FAULT (or RUN_END of a failed run): one line
