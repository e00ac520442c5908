//! Shards: part I of N of a run's blocks (`phcf run --shard`) or of a sweep's cells
//! (`phcf sweep --shard`), contiguous ranges ⌊I·C/N⌋ .. ⌊(I+1)·C/N⌋ of the C items, so that the
//! shards together hold every item exactly once, in order.

use crate::EnsembleError;
use std::ops::Range;

/// One part of a run or sweep: index I of N, 0 ≤ I < N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// I.
    pub index: u64,
    /// N.
    pub count: u64,
}

impl Shard {
    /// The whole run.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Part `index` of `count`: an error unless N ≥ 1 and 0 ≤ I < N.
    pub fn new(index: u64, count: u64) -> Result<Shard, EnsembleError> {
        if count == 0 || index >= count {
            return Err(EnsembleError::Invalid(format!(
                "I = {index}, N = {count}: must have N >= 1 and 0 <= I < N"
            )));
        }
        Ok(Shard { index, count })
    }

    /// Items ⌊I·C/N⌋ .. ⌊(I+1)·C/N⌋ of `items` = C ≥ N.
    fn part(&self, items: u64) -> Range<u64> {
        let edge = |i: u64| (u128::from(i) * u128::from(items) / u128::from(self.count)) as u64;
        edge(self.index)..edge(self.index + 1)
    }

    /// Its blocks among the `blocks` blocks of a run; an error when N exceeds them.
    pub fn blocks(&self, blocks: u64) -> Result<Range<u64>, EnsembleError> {
        if self.count > blocks {
            return Err(EnsembleError::Invalid(format!(
                "--shard {self}: N = {} exceeds the {blocks} blocks of 64 replicas of this run",
                self.count
            )));
        }
        Ok(self.part(blocks))
    }

    /// Its cells among the `cells` cells of a sweep's grid; an error when N exceeds them.
    pub fn cells(&self, cells: u32) -> Result<Range<u32>, EnsembleError> {
        if self.count > u64::from(cells) {
            return Err(EnsembleError::Invalid(format!(
                "--shard {self}: N = {} exceeds the {cells} cells of the grid",
                self.count
            )));
        }
        let r = self.part(u64::from(cells));
        Ok(r.start as u32..r.end as u32)
    }
}

/// Why the parts of a merge do not cover every item exactly once ([`cover`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Gap {
    /// Part `part` holds `item`, past the last item.
    Past {
        /// The part.
        part: usize,
        /// The item.
        item: u64,
    },
    /// Parts `first` and `second` both hold `item`.
    Twice {
        /// The part seen first.
        first: usize,
        /// The part seen second.
        second: usize,
        /// The item.
        item: u64,
    },
    /// No part holds the items of this range (the first such run).
    Missing(Range<u64>),
}

/// Checks that the `parts` (each the items it holds, in its order) hold each of the items
/// 0..`total` exactly once, and returns for each item its (part, position in the part); the
/// first problem, in the order of the parts and their items, otherwise.
pub fn cover(total: u64, parts: &[Vec<u64>]) -> Result<Vec<(usize, usize)>, Gap> {
    let mut owner: Vec<Option<(usize, usize)>> = vec![None; total as usize];
    for (part, items) in parts.iter().enumerate() {
        for (i, &item) in items.iter().enumerate() {
            let slot = owner.get_mut(item as usize).ok_or(Gap::Past { part, item })?;
            if let Some((first, _)) = *slot {
                return Err(Gap::Twice { first, second: part, item });
            }
            *slot = Some((part, i));
        }
    }
    if let Some(i) = owner.iter().position(Option::is_none) {
        let end = owner[i..].iter().position(Option::is_some).map_or(owner.len(), |n| i + n);
        return Err(Gap::Missing(i as u64..end as u64));
    }
    Ok(owner.into_iter().map(|o| o.expect("checked")).collect())
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_item_once_in_order() {
        for (items, n) in [(10u64, 3u64), (7, 7), (1, 1), (1000, 64)] {
            let mut next = 0;
            for i in 0..n {
                let r = Shard::new(i, n).unwrap().blocks(items).unwrap();
                assert_eq!(r.start, next);
                assert!(r.end > r.start);
                next = r.end;
            }
            assert_eq!(next, items);
        }
        // 3 of 10: ⌊10/3⌋ = 3, ⌊20/3⌋ = 6.
        assert_eq!(Shard::new(1, 3).unwrap().cells(10).unwrap(), 3..6);
        assert!(Shard::new(0, 4).unwrap().cells(3).is_err());
        assert!(Shard::new(3, 3).is_err() && Shard::new(0, 0).is_err());
        assert_eq!(Shard::new(2, 5).unwrap().to_string(), "2/5");
    }

    #[test]
    fn cover_finds_every_item_once_or_the_first_gap() {
        assert_eq!(cover(3, &[vec![2], vec![0, 1]]), Ok(vec![(1, 0), (1, 1), (0, 0)]));
        assert_eq!(cover(2, &[vec![0, 2]]), Err(Gap::Past { part: 0, item: 2 }));
        assert_eq!(
            cover(2, &[vec![0, 1], vec![1]]),
            Err(Gap::Twice { first: 0, second: 1, item: 1 })
        );
        assert_eq!(cover(5, &[vec![0], vec![3]]), Err(Gap::Missing(1..3)));
        assert_eq!(cover(3, &[vec![0]]), Err(Gap::Missing(1..3)));
    }
}
