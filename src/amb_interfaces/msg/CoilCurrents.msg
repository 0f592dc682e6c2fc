# Control currents of the bearing coils (deviation from the bias current).
std_msgs/Header header   # stamp: sim time of the sample the currents answer
uint64 sample            # sample index k of the displacement they answer
string[] axes            # bearing axis names, e.g. [x_a, x_b, y_a, y_b]
float64[] current        # [A] control current per axis, same order as axes
