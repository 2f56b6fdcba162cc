//! A latency histogram of fixed size: the node records the time from taking a JointState
//! to having published its outputs once per update, for hours at kHz rates, so it keeps
//! counts in log-linear buckets (the HdrHistogram layout) instead of the samples:
//! memory and the cost of a record stay constant, and a quantile is exact to the bucket,
//! 1/32 of its octave (about 3%).

use std::time::Duration;

/// Sub-buckets per octave (a power of two): the relative resolution.
const SUB: u64 = 32;
const SUB_BITS: u32 = SUB.trailing_zeros();
/// Values below `2 * SUB` ns have a bucket each.
const LINEAR: u64 = 2 * SUB;
/// Octaves above the linear range: up to 2^(6 + 36) ns, about 73 minutes.
const OCTAVES: u64 = 36;
const BUCKETS: usize = (LINEAR + OCTAVES * SUB) as usize;

/// Counts of durations (ns) in log-linear buckets, with the exact maximum.
#[derive(Clone)]
pub struct LatencyHistogram {
    counts: Box<[u64; BUCKETS]>,
    total: u64,
    max_ns: u64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        LatencyHistogram {
            counts: Box::new([0; BUCKETS]),
            total: 0,
            max_ns: 0,
        }
    }
}

impl std::fmt::Debug for LatencyHistogram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LatencyHistogram")
            .field("count", &self.total)
            .field("median", &self.quantile(0.5))
            .field("max", &self.max())
            .finish()
    }
}

/// The bucket of `ns`: itself below `LINEAR`, else octave and the next `SUB_BITS` bits.
fn bucket(ns: u64) -> usize {
    if ns < LINEAR {
        return ns as usize;
    }
    let octave = 63 - u64::from(ns.leading_zeros()); // >= SUB_BITS + 1
    let sub = (ns >> (octave - u64::from(SUB_BITS))) & (SUB - 1);
    let i = LINEAR + (octave - u64::from(SUB_BITS) - 1) * SUB + sub;
    (i as usize).min(BUCKETS - 1)
}

/// The smallest value of bucket `i` and its width.
fn bucket_range(i: usize) -> (u64, u64) {
    let i = i as u64;
    if i < LINEAR {
        return (i, 1);
    }
    let octave = (i - LINEAR) / SUB + u64::from(SUB_BITS) + 1;
    let sub = (i - LINEAR) % SUB;
    let width = 1u64 << (octave - u64::from(SUB_BITS));
    ((SUB + sub) * width, width)
}

impl LatencyHistogram {
    /// Counts one duration (durations beyond the last octave count in the last bucket).
    pub fn record(&mut self, d: Duration) {
        let ns = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        self.counts[bucket(ns)] += 1;
        self.total += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// Durations counted.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// The longest duration counted.
    pub fn max(&self) -> Option<Duration> {
        (self.total > 0).then(|| Duration::from_nanos(self.max_ns))
    }

    /// The `q`-quantile (0..=1; the sample of rank ceil(q n)), as the middle of its bucket
    /// and at most the maximum; `None` when nothing was counted.
    pub fn quantile(&self, q: f64) -> Option<Duration> {
        if self.total == 0 {
            return None;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                let (low, width) = bucket_range(i);
                let mid = low + width / 2;
                return Some(Duration::from_nanos(mid.min(self.max_ns)));
            }
        }
        self.max()
    }

    /// Forgets every count.
    pub fn clear(&mut self) {
        self.counts.fill(0);
        self.total = 0;
        self.max_ns = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_tile_the_range_without_gaps() {
        let mut next = 0;
        for i in 0..BUCKETS {
            let (low, width) = bucket_range(i);
            assert_eq!(low, next, "bucket {i}");
            assert_eq!(bucket(low), i);
            assert_eq!(bucket(low + width - 1), i);
            next = low + width;
        }
        // The last octave ends past an hour.
        assert!(next > 3_600_000_000_000);
    }

    #[test]
    fn quantiles_are_within_the_resolution() {
        let mut h = LatencyHistogram::default();
        assert_eq!(h.quantile(0.5), None);
        assert_eq!(h.max(), None);
        // 1..=10000 µs: the q-quantile is q * 10 ms.
        for us in 1..=10_000u64 {
            h.record(Duration::from_micros(us));
        }
        assert_eq!(h.count(), 10_000);
        for (q, want_us) in [
            (0.5, 5_000.0),
            (0.9, 9_000.0),
            (0.99, 9_900.0),
            (0.01, 100.0),
        ] {
            let got = h.quantile(q).unwrap().as_secs_f64() * 1e6;
            assert!(
                (got - want_us).abs() <= want_us / SUB as f64,
                "q {q}: {got} µs, want {want_us}"
            );
        }
        assert_eq!(h.max(), Some(Duration::from_micros(10_000)));
        assert_eq!(h.quantile(1.0), Some(Duration::from_micros(10_000)));
        h.clear();
        assert_eq!((h.count(), h.quantile(0.5)), (0, None));
    }

    #[test]
    fn small_and_huge_durations_are_counted() {
        let mut h = LatencyHistogram::default();
        h.record(Duration::from_nanos(3));
        h.record(Duration::from_secs(1_000_000));
        assert_eq!(h.quantile(0.0), Some(Duration::from_nanos(3)));
        assert_eq!(h.count(), 2);
        assert_eq!(h.max(), Some(Duration::from_secs(1_000_000)));
    }
}
