# Truth state of the simulated plant (not available on a real machine).
std_msgs/Header header   # stamp: sim time of the state
uint64 sample            # sample index k
string[] coordinates     # names of the generalized coordinates, e.g. [x, theta_y, y, theta_x]
float64[] q              # generalized coordinates [m] or [rad], same order as coordinates
float64[] dq             # their time derivatives [m/s] or [rad/s]
float64 rotor_speed      # [rad/s] spin speed Omega
bool touchdown           # true while the rotor touches a touchdown bearing
uint32 touchdown_events  # number of contact events since start
string source            # publisher identity, as in Displacement.source
