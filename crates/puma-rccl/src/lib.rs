//! PUMA 560/760 arm kinematics, joint limits, and RCCL-style interpolation of joint-velocity
//! setpoints into smooth trajectories.
//!
//! Status: not built yet (see the issue "puma-rccl: PUMA 560/760 kinematics").
