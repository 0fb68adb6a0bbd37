# Contact between one condyle of the femoral component and the tibial insert,
# summed over the grid nodes of that condyle that are in contact.
# Vectors are in frame `tibia` (the insert); SI units.

# Resultant contact force on the femur [N].
geometry_msgs/Vector3 force

# Resultant contact moment on the femur about the femur origin [N*m].
geometry_msgs/Vector3 moment

# Contact area: sum of the areas of the nodes in contact [m^2].
float64 area

# Largest nodal contact pressure [Pa].
float64 max_pressure

# Centre of pressure: pressure-weighted mean of the contact node positions [m].
geometry_msgs/Point centre_of_pressure

# Number of grid nodes in contact.
uint32 node_count
