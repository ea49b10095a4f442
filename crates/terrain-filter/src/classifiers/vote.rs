//! The vote of one ensemble member (a forest's tree, a fern) from its class
//! counts, shared by the random forest and the random ferns (ALGORITHMS.md
//! §2.6, §2.7).

/// Index of the largest count, ties to the lowest index (A2). 0 for an empty
/// slice.
#[inline]
pub(crate) fn argmax_count(counts: &[u32]) -> usize {
    let mut best = 0;
    for (j, &c) in counts.iter().enumerate().skip(1) {
        if c > counts[best] {
            best = j;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_go_to_the_lowest_index() {
        assert_eq!(argmax_count(&[1, 3, 3]), 1);
        assert_eq!(argmax_count(&[2, 2, 0]), 0);
        assert_eq!(argmax_count(&[0, 0, 5]), 2);
        assert_eq!(argmax_count(&[]), 0);
    }
}
