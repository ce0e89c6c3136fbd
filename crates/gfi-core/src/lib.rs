//! Guided Table Fill In (GFI): the learner of Schneider & Brown's "Efficient Search for Robot
//! Skill Learning".
//!
//! This crate will own the table of entries (action, result, effort, goodness), goodness,
//! goal choice with automatic range expansion, candidate generation, Moore's
//! probability-of-success screen, the random fill-in baseline and persistence. It knows no
//! physics: anything that executes an action and reports a result and an effort is a plant.
//!
//! Status: not built yet (see the issue "gfi-core: the Guided Table Fill In learner").
