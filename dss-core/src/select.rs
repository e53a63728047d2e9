//! Selection of the k-th smallest value (the elite threshold of the stochastic search).

/// The value that would be at index `k` of `v` sorted ascending; `v` is reordered. `None` if
/// `k` is out of range.
///
/// Quickselect with Hoare's partition around the median of three, in place and without
/// recursion: a few hundred bytes of code (the core library's introselect takes about 2 KB of
/// firmware flash). The k-th value is unique, so any correct selection returns the same one.
/// Expected time is linear; inputs built to defeat the median of three take quadratic time,
/// which random sample costs do not. Values that do not compare (NaN) end the scans like
/// equal ones do, so it terminates on any input.
pub(crate) fn select_nth<T: PartialOrd + Copy>(v: &mut [T], k: usize) -> Option<T> {
    if k >= v.len() {
        return None;
    }
    let (mut lo, mut hi) = (0, v.len() - 1);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if v[mid] < v[lo] {
            v.swap(mid, lo);
        }
        if v[hi] < v[lo] {
            v.swap(hi, lo);
        }
        if v[hi] < v[mid] {
            v.swap(hi, mid);
        }
        let pivot = v[mid];
        // Afterwards v[lo..=j] <= pivot <= v[j + 1..=hi], with lo <= j < hi.
        let (mut i, mut j) = (lo, hi);
        let j = loop {
            while v[i] < pivot {
                i += 1;
            }
            while pivot < v[j] {
                j -= 1;
            }
            if i >= j {
                break j;
            }
            v.swap(i, j);
            i += 1;
            j -= 1;
        };
        if k <= j {
            hi = j;
        } else {
            lo = j + 1;
        }
    }
    Some(v[k])
}

#[cfg(test)]
mod tests {
    use super::select_nth;

    /// A small deterministic generator (xorshift), so the test needs no crate.
    fn values(n: usize, seed: u32, range: u32) -> [u32; 64] {
        let mut x = seed | 1;
        let mut out = [0; 64];
        for v in out[..n].iter_mut() {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            *v = x % range;
        }
        out
    }

    #[test]
    fn selects_what_sorting_puts_at_k() {
        // Every length up to 20 and a few longer ones (the test also runs under Miri).
        for n in (1..=20).chain([31, 32, 33, 64]) {
            for (seed, range) in [(1, 1000), (7, 3), (99, 1)] {
                for k in 0..n {
                    let mut v = values(n, seed + n as u32, range);
                    let mut sorted = v;
                    sorted[..n].sort_unstable();
                    assert_eq!(select_nth(&mut v[..n], k), Some(sorted[k]), "n {n} k {k}");
                    // A permutation: the same multiset.
                    v[..n].sort_unstable();
                    assert_eq!(v[..n], sorted[..n]);
                }
            }
        }
    }

    #[test]
    fn sorted_reversed_and_out_of_range() {
        let mut up: [u32; 50] = core::array::from_fn(|i| i as u32);
        let mut down: [u32; 50] = core::array::from_fn(|i| 49 - i as u32);
        for k in 0..50 {
            assert_eq!(select_nth(&mut up, k), Some(k as u32));
            assert_eq!(select_nth(&mut down, k), Some(k as u32));
        }
        assert_eq!(select_nth(&mut up, 50), None);
        assert_eq!(select_nth::<u32>(&mut [], 0), None);
    }

    #[test]
    fn terminates_with_nan() {
        let mut v = [3.0f32, f32::NAN, 1.0, f32::NAN, 2.0, 0.5, f32::NAN];
        for k in 0..v.len() {
            assert!(select_nth(&mut v, k).is_some());
        }
    }
}
