//! The Sobol' sequence (MODEL.md §10 "Sampling"): 32-bit direction numbers from the Joe–Kuo
//! table, points in Gray-code order (the order of Joe and Kuo's own generator and of scipy's
//! `qmc.Sobol`), and a seeded digital scrambling.
//!
//! # Scrambling
//! Matoušek's linear matrix scramble with a digital shift (J. Matoušek, "On the L2-discrepancy
//! for anchored boxes", J. Complexity 14 (1998) 527–556; the scheme scipy's `qmc.Sobol` uses):
//! for each dimension a random lower-triangular 32×32 binary matrix L with unit diagonal
//! multiplies every direction number, and a random 32-bit shift e is XORed onto every point:
//! x' = L·x ⊕ e over GF(2), digit by digit. L is invertible and digit k of x' depends only on
//! digits 1..k of x, so every elementary interval of the net is mapped onto one of the same
//! size: the scrambled points keep the (t, m, s)-net property, in particular n = 2^m points put
//! exactly one point in each [k/n, (k+1)/n) of every dimension, and each point is uniform on
//! (0, 1). The bits come from `wetclutch_optim::Rng` seeded with the study's seed, dimension by
//! dimension (32 matrix rows, then the shift), so the first d dimensions of a sample are the
//! same whatever the total number of dimensions.

use wetclutch_optim::Rng;

use super::joe_kuo::JOE_KUO;
use super::SamplingError;

/// Bits per coordinate: points are multiples of 2⁻³², enough for 2³² points.
const BITS: usize = 32;

/// The unscrambled Sobol' sequence in `dims` dimensions, for checking against published
/// points and as the source of the scrambled samples.
#[derive(Clone, Debug)]
pub struct SobolSequence {
    /// `directions[j][k]` = v_{k+1} of dimension j + 1, the binary fraction m_{k+1}/2^{k+1}
    /// as a 32-bit integer.
    directions: Vec<[u32; BITS]>,
}

impl SobolSequence {
    /// The direction numbers of dimensions 1..=dims. `dims` must be in 1..=[`MAX_DIMENSIONS`].
    ///
    /// [`MAX_DIMENSIONS`]: super::MAX_DIMENSIONS
    pub fn new(dims: usize) -> Result<Self, SamplingError> {
        super::check_dims(dims)?;
        let directions = (0..dims).map(directions_of).collect();
        Ok(Self { directions })
    }

    /// Point `index` (0-based) of the unscrambled sequence, each coordinate a multiple of
    /// 2⁻³² in [0, 1): the XOR of the direction numbers selected by the bits of the Gray code
    /// index ⊕ (index >> 1). Point 0 is the origin, as in scipy's `qmc.Sobol(d,
    /// scramble=False)` and in Joe and Kuo's generator; point i of either is point i here.
    pub fn point(&self, index: u32) -> Vec<f64> {
        let gray = index ^ (index >> 1);
        self.directions
            .iter()
            .map(|v| f64::from(digital_point(v, gray)) / CELLS)
            .collect()
    }

    /// n points of the seeded scrambled sequence (see the module doc), each coordinate
    /// strictly inside (0, 1): the 32-bit value plus half a cell, (x + ½)·2⁻³², so that
    /// inverse CDFs stay finite. Row i is point i. The caller checks n ≤ 2³².
    pub(super) fn scrambled(&self, n: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = Rng::new(seed);
        let mut directions = Vec::with_capacity(self.directions.len());
        let mut x = Vec::with_capacity(self.directions.len());
        for v in &self.directions {
            let matrix = lower_triangular(&mut rng);
            x.push((rng.next_u64() >> 32) as u32);
            directions.push(v.map(|vk| multiply(&matrix, vk)));
        }
        let mut rows = Vec::with_capacity(n);
        for i in 0..n {
            // Gray-code order: point i differs from point i − 1 by the direction number of
            // the lowest set bit of i; point 0 is the shift.
            if i > 0 {
                let k = i.trailing_zeros() as usize;
                for (xj, v) in x.iter_mut().zip(&directions) {
                    *xj ^= v[k];
                }
            }
            rows.push(x.iter().map(|&xj| to_unit(xj)).collect());
        }
        rows
    }
}

/// 2³², the number of 32-bit cells of (0, 1).
const CELLS: f64 = 4_294_967_296.0;

/// (x + ½)·2⁻³²: the centre of the 32-bit cell x, strictly inside (0, 1). Exact in f64.
fn to_unit(x: u32) -> f64 {
    (f64::from(x) + 0.5) / CELLS
}

/// The XOR of v_{k+1} over the set bits k of `bits`.
fn digital_point(v: &[u32; BITS], bits: u32) -> u32 {
    (0..BITS)
        .filter(|&k| bits >> k & 1 == 1)
        .fold(0, |x, k| x ^ v[k])
}

/// The direction numbers v_1..v_32 of dimension j + 1 (Joe and Kuo's recurrence):
/// v_k = m_k·2^{32−k} for k ≤ s, then
/// v_k = v_{k−s} ⊕ (v_{k−s} >> s) ⊕ ⊕_{i=1}^{s−1} a_i·v_{k−i}, a_i bit s − 1 − i of a.
/// Dimension 1 has every m_k = 1 (the van der Corput sequence).
fn directions_of(j: usize) -> [u32; BITS] {
    let mut v = [0u32; BITS];
    if j == 0 {
        for (k, vk) in v.iter_mut().enumerate() {
            *vk = 1 << (BITS - 1 - k);
        }
        return v;
    }
    let (_, s, a, m) = JOE_KUO[j - 1];
    let s = s as usize;
    for k in 0..BITS {
        v[k] = if k < s {
            m[k] << (BITS - 1 - k)
        } else {
            let mut vk = v[k - s] ^ (v[k - s] >> s);
            for i in 1..s {
                if (a >> (s - 1 - i)) & 1 == 1 {
                    vk ^= v[k - i];
                }
            }
            vk
        };
    }
    v
}

/// A random lower-triangular binary matrix with unit diagonal, as its rows: row r (output
/// digit r + 1, bit 31 − r) is a mask over the input's bits 31 − r..=31 (digits 1..=r + 1)
/// with bit 31 − r set.
fn lower_triangular(rng: &mut Rng) -> [u32; BITS] {
    let mut rows = [0u32; BITS];
    for (r, row) in rows.iter_mut().enumerate() {
        let diagonal = 1u32 << (BITS - 1 - r);
        // The bits above the diagonal's bit are the digits before it.
        let earlier_digits = !(diagonal | (diagonal - 1));
        *row = diagonal | ((rng.next_u64() >> 32) as u32 & earlier_digits);
    }
    rows
}

/// L·x over GF(2): output digit r is the parity of row r AND x.
fn multiply(rows: &[u32; BITS], x: u32) -> u32 {
    rows.iter().enumerate().fold(0, |y, (r, &row)| {
        y | (((row & x).count_ones() & 1) << (BITS - 1 - r))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Joe and Kuo's recurrence written out by hand for dimension 3 (s = 2, a = 1, m = 1, 3):
    /// m_k = 2·a_1·m_{k−1} ⊕ 2²·m_{k−2} ⊕ m_{k−2} (Bratley and Fox's form of the same
    /// recurrence), so m_3 = 2·3 ⊕ 4·1 ⊕ 1 = 6 ⊕ 5 = 3, m_4 = 2·3 ⊕ 4·3 ⊕ 3 = 6 ⊕ 15 = 9.
    #[test]
    fn recurrence_matches_the_integer_form() {
        let v = directions_of(2);
        let m: Vec<u32> = (0..4).map(|k| v[k] >> (BITS - 1 - k)).collect();
        assert_eq!(m, vec![1, 3, 3, 9]);
    }

    #[test]
    fn the_scramble_is_invertible_lower_triangular() {
        let rows = lower_triangular(&mut Rng::new(7));
        for (r, row) in rows.iter().enumerate() {
            assert_eq!(row.trailing_zeros() as usize, BITS - 1 - r, "row {r}");
        }
        // Lower triangular: the first k output digits depend on the first k input digits.
        let x = 0xDEAD_BEEF_u32;
        for k in 1..BITS {
            let high = !((1u32 << (BITS - k)) - 1);
            assert_eq!(multiply(&rows, x) & high, multiply(&rows, x & high) & high);
        }
    }
}
