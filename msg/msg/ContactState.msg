# Tibiofemoral contact, per condyle (published on /knee/contact).
# header.frame_id is `tibia`; header.stamp is the simulation time of the state.

std_msgs/Header header

# Medial condyle.
CondyleContact medial

# Lateral condyle.
CondyleContact lateral
