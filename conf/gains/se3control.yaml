# rotorpy's SE3Control gains (kp_pos, kd_pos, kp_att, kd_att) as rmp's: with
# body.torque_input=acceleration rmp's torque is an angular acceleration, as SE3Control's
# J^-1 M is, so kR = kp_att and kOmega = kd_att (docs/trajectories.md).
kR: 544.0
kq: 6.5
kv: 4.0
kOmega: 46.64
