//! The UAV navigation and target-finding POMDP (paper Section 4).
