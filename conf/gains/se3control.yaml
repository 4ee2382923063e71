# rotorpy's SE3Control gains as rmp's (docs/trajectories.md): kq = kp_pos, kv = kd_pos (its x-y
# gains: rmp's are one per loop, SE3Control's z gains are 15 and 9), and, since rmp's attitude
# loop gives the model body (conf/body) the angular acceleration -J^-1 (kR e_R + kOmega e_Omega),
# kR = kp_att J_x = 544 x 0.082 and kOmega = kd_att J_x = 46.64 x 0.082 (SE3Control's roll loop).
kR: 44.608
kq: 6.5
kv: 4.0
kOmega: 3.82448
