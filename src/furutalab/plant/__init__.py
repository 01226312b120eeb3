"""The plant: Table 1 parameters, the Lagrangian model of Eq. (1), friction, disturbances and the simulated rig."""
