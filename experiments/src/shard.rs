//! `raylab run --shard K/N`: one of N parts of a spec's work, for running a sweep on
//! several machines (a Slurm job array, GNU parallel) and merging the parts afterwards
//! with `raylab merge` (`crate::merge`).
//!
//! The work of a spec comes in pieces that each run whole in one part: every structure
//! unit of `crate::sweep` (experiment × scene × threads, with all its ray kinds and
//! structures) and every scene × threads of an experiment that times kernels or renders.
//! Pieces are assigned greedily, largest estimated cost first (`crate::cost`), each to
//! the part with the least cost so far, ties to the lower part, so that every process
//! that plans the same spec over the same scenes makes the same split.
//!
//! A structure cell that two experiments share is measured once, by the unit of the
//! first (`crate::sweep`); the part that holds that unit also writes the copies into the
//! other experiments' rows, so every part's CSVs are complete for the pieces it ran and
//! the merge only has to put rows in order.

use serde::{Deserialize, Serialize};
use std::fmt;

/// The K-th of N parts (1-based), as `--shard K/N` names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// K, in `1..=count`.
    pub index: usize,
    /// N.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N` with K in `1..=N`; the error says what is wrong (clap adds the flag).
    pub fn parse(text: &str) -> Result<Shard, String> {
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| "expected K/N, such as 2/8".to_owned())?;
        let number = |s: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| format!("expected K/N with whole numbers, such as 2/8, not '{s}'"))
        };
        let (index, count) = (number(k)?, number(n)?);
        if count == 0 {
            return Err("N must be at least 1".to_owned());
        }
        if index == 0 || index > count {
            return Err(format!("K must be in 1..={count} (N), not {index}"));
        }
        Ok(Shard { index, count })
    }

    /// Whether a piece assigned to part `part` (0-based, as [`partition`] numbers them)
    /// is this shard's.
    pub fn holds(self, part: usize) -> bool {
        part + 1 == self.index
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The part (0-based, below `parts`) of each piece of the given estimated costs: largest
/// first, each to the least loaded part, ties to the earlier piece and the lower part.
pub fn partition(costs: &[u128], parts: usize) -> Vec<usize> {
    // Parts beyond the number of pieces would stay empty: a piece goes to the first part
    // of least load, and while fewer pieces than parts are placed some earlier part is
    // still empty. So an N of any size needs no more than one load per piece.
    let mut load = vec![0u128; parts.min(costs.len()).max(1)];
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].cmp(&costs[a]).then(a.cmp(&b)));
    let mut part = vec![0; costs.len()];
    for i in order {
        // `min_by_key` keeps the first of equal loads: the lower part.
        let least = (0..load.len()).min_by_key(|&p| load[p]).unwrap_or(0);
        load[least] += costs[i];
        part[i] = least;
    }
    part
}

/// What a shard's `run.json` says of it, for the merge: which part it is and which rows
/// of each experiment its CSVs hold.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShardRecord {
    /// `K/N`, as `index` and `count`.
    #[serde(flatten)]
    pub shard: Shard,
    /// Per experiment of the spec, in order: the slots (`crate::run::Slots`) this part
    /// measured and how many rows each gave, in the order of the experiment's CSV.
    pub slots: Vec<Vec<SlotRows>>,
}

/// One slot of an experiment and its rows in a shard's CSV.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SlotRows {
    pub slot: usize,
    pub rows: usize,
}

/// FNV-1a (64 bits) of `bytes` in hex: an identity for a spec that every machine and
/// compiler computes alike, which std's hasher does not promise.
pub fn fingerprint(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_of_n_is_parsed_and_anything_else_refused() {
        assert_eq!(Shard::parse("2/3"), Ok(Shard { index: 2, count: 3 }));
        assert_eq!(Shard::parse("1/1").map(|s| s.to_string()), Ok("1/1".into()));
        for bad in ["0/3", "4/3", "3", "a/3", "2/", "-1/3", "1/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        assert!(Shard::parse("2/3").unwrap().holds(1));
    }

    #[test]
    fn greedy_puts_the_largest_first_on_the_least_loaded_part() {
        assert_eq!(partition(&[5, 9, 3, 4, 1], 2), vec![1, 0, 0, 1, 1]);
        // Equal costs go round the parts in piece order.
        assert_eq!(partition(&[1, 1, 1, 1], 3), vec![0, 1, 2, 0]);
        // More parts than pieces: one piece each, the later parts empty.
        assert_eq!(partition(&[2, 7, 0], 1000), vec![1, 0, 2]);
        assert_eq!(partition(&[], 3), Vec::<usize>::new());
    }

    #[test]
    fn fingerprints_are_fnv_1a() {
        assert_eq!(fingerprint(b""), "cbf29ce484222325");
        assert_eq!(fingerprint(b"a"), "af63dc4c8601ec8c");
    }
}
