# Every selected link pair's instantaneous screw axis at one instant, stamped with the
# input JointState's stamp and expressed in the base frame (header.frame_id).

std_msgs/Header header
# Mechanism (URDF robot) name.
string mechanism
# Degrees of freedom of the mechanism at this instant (from the velocity analysis).
uint32 mobility
# True when the input JointState carried no velocities: rates and twists are for a unit
# rate of the input joint (the axes themselves do not depend on it).
bool unit_rate
ScrewAxis[] axes
