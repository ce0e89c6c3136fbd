//! The rigid 1-d and 2-d ball throwers of the GFI paper (its §3.1), in closed form.
//!
//! Status: not built yet (see the issue "thrower-rigid").
