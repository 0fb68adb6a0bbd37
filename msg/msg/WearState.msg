# Wear and creep of the tibial insert (published on /knee/wear).
# header.frame_id is `tibia`; header.stamp is the simulation time of the state.

std_msgs/Header header

# Gait cycles the estimates refer to, simulated or extrapolated [1].
float64 cycles

# Method (i): Archard law, constant wear coefficient.
WearEstimate method_i

# Method (ii): Archard law, wear coefficient from cross-shear and pressure (Kang).
WearEstimate method_ii

# Method (iii): wear from contact area, sliding distance and cross-shear (Abdelgaied).
WearEstimate method_iii
