//! The flexible meter-stick thrower of the GFI paper (its §4): a segmented elastica clamped to
//! the arm, cup contact, release and recapture, and the static sag found by Newton.
//!
//! Status: not built yet.
