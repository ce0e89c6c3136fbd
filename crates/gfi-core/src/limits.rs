//! Upper bounds on every count a configuration or a call can ask for. Each is far beyond any
//! useful setting and well inside what the machine can allocate and index, so that a mistyped
//! count (10¹¹ candidates, `usize::MAX` neighbours) is refused with
//! [`GfiError::TooLarge`](crate::GfiError::TooLarge) instead of wrapping, aborting on
//! allocation or running out of memory. Sums of counts are formed with checked arithmetic.

use crate::error::GfiError;

/// Candidates generated in one iteration, all sources together (the paper's GFI uses 10).
pub const MAX_CANDIDATES: usize = 1 << 16;

/// Lowest-penalty entries combinations are drawn from (default 32).
pub const MAX_COMBINATION_POOL: usize = 1 << 16;

/// Goodness neighbourhood K (default 5).
pub const MAX_GOODNESS_K: usize = 1 << 12;

/// Leaves a budgeted nearest-action search may visit (default 32).
pub const MAX_SEARCH_LEAVES: usize = 1 << 24;

/// Entries in a table, hence executions of one learner: the indices number entries with
/// `u32` and keep `u32::MAX` as "none".
pub const MAX_ENTRIES: usize = (u32::MAX - 1) as usize;

/// Proposals pending at once ([`crate::Learner::propose_batch`]): room for a cluster of
/// thousands of workers; each proposal's goal and source are compared with every pending one.
pub const MAX_PENDING: usize = 1 << 12;

/// Goals in an evaluation grid ([`crate::query::grid`]).
pub const MAX_GRID_POINTS: usize = 1 << 28;

/// Bytes of a learner's metadata text ([`crate::Learner::set_metadata`]): 1 MiB, room for a
/// plant's hello many times over.
pub const MAX_METADATA_BYTES: usize = 1 << 20;

/// `TooLarge` unless `requested <= limit`.
pub(crate) fn at_most(what: &'static str, requested: usize, limit: usize) -> Result<(), GfiError> {
    if requested <= limit {
        Ok(())
    } else {
        Err(GfiError::TooLarge { what, requested: requested as u128, limit: limit as u128 })
    }
}

/// The sum of `counts`, refused beyond `limit` (never wraps).
pub(crate) fn checked_sum(
    what: &'static str,
    counts: &[usize],
    limit: usize,
) -> Result<usize, GfiError> {
    let total = counts.iter().map(|&c| c as u128).sum::<u128>();
    if total <= limit as u128 {
        Ok(total as usize)
    } else {
        Err(GfiError::TooLarge { what, requested: total, limit: limit as u128 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_near_the_top_of_usize_are_refused_not_wrapped() {
        assert_eq!(checked_sum("c", &[3, 4], 10), Ok(7));
        let e = checked_sum("c", &[usize::MAX, 2], MAX_CANDIDATES).unwrap_err();
        assert_eq!(
            e,
            GfiError::TooLarge {
                what: "c",
                requested: usize::MAX as u128 + 2,
                limit: MAX_CANDIDATES as u128
            }
        );
        assert!(at_most("k", MAX_GOODNESS_K + 1, MAX_GOODNESS_K).is_err());
        assert!(at_most("k", MAX_GOODNESS_K, MAX_GOODNESS_K).is_ok());
    }
}
