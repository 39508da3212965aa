//! Contact bands and the rubbing speeds, independent of the sweep grid (MODEL.md §5.3 step 4).
//!
//! Contact comes in bands of speed: the high-speed band where the unbalance overcomes the
//! aerated film (the paper's rubbing onset), and narrow bands at the rupture fold, a few rpm
//! wide, that a coarse grid steps over. Between two neighbouring grid speeds whose
//! [`PointState`] differs — the film state of a gap (full ↔ ruptured ↔ aerated), the sign of
//! the stability margin, or the contact flag — the interval is bisected, recursively on both
//! halves wherever the states still differ, until it is at most [`RESOLUTION_RPM`] wide.
//! Where the states at both ends of an interval agree, nothing inside is looked at: a band that
//! opens and closes again between two equal states without any change of film or stability is
//! not found (the film and stability changes are what bring the fold bands to light).
//!
//! Intervals are independent, so they are refined in parallel (rayon); every evaluation is
//! deterministic and the results are merged in speed order, so the bands are bit-identical on
//! any number of threads.

use crate::error::SweepError;
use crate::film::FilmRegime;

/// Width to which every band end is bisected (MODEL.md §5.3 step 4).
pub const RESOLUTION_RPM: f64 = 1.0;

/// A band of speeds with contact, [from, to] (MODEL.md §5.3 step 4): `from` is the first
/// evaluated speed with contact (within 1 rpm of the true start), `to` the last one (within
/// 1 rpm of the true end), or the highest sweep speed for a band still open there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactBand {
    pub from_rpm: f64,
    pub to_rpm: f64,
}

/// What the band search compares between speeds: the film state of every gap at
/// equilibrium (plate by plate, lower then upper), whether any plate is unstable, and whether
/// any plate touches.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PointState {
    pub regimes: Vec<FilmRegime>,
    pub unstable: bool,
    pub contact: bool,
}

/// One evaluated speed of the band search.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    pub speed_rpm: f64,
    pub state: PointState,
}

/// The bands of contact up to the highest of the sorted `grid` speeds, refining between grid
/// neighbours with `probe` (module docs). `probe(rpm)` evaluates the pack at one speed.
pub fn contact_bands<F>(grid: &[Probe], probe: &F) -> Result<Vec<ContactBand>, SweepError>
where
    F: Fn(f64) -> Result<PointState, SweepError> + Sync,
{
    use rayon::prelude::*;
    let refined: Vec<Vec<Probe>> = grid
        .par_windows(2)
        .map(|pair| refine(&pair[0], &pair[1], probe))
        .collect::<Result<_, _>>()?;
    let mut speeds: Vec<(f64, bool)> = Vec::with_capacity(grid.len());
    for (i, g) in grid.iter().enumerate() {
        speeds.push((g.speed_rpm, g.state.contact));
        if let Some(inner) = refined.get(i) {
            speeds.extend(inner.iter().map(|p| (p.speed_rpm, p.state.contact)));
        }
    }
    Ok(bands_of(&speeds))
}

/// The probes strictly between `lo` and `hi`, in ascending speed, from bisecting while the
/// states differ and the interval is wider than [`RESOLUTION_RPM`]. Probes are at whole rpm
/// (an interval wider than 1 rpm always holds one), so band ends are whole speeds that a 1 rpm
/// scan would also visit.
fn refine<F>(lo: &Probe, hi: &Probe, probe: &F) -> Result<Vec<Probe>, SweepError>
where
    F: Fn(f64) -> Result<PointState, SweepError> + Sync,
{
    if lo.state == hi.state || hi.speed_rpm - lo.speed_rpm <= RESOLUTION_RPM {
        return Ok(Vec::new());
    }
    let speed_rpm = whole_midpoint(lo.speed_rpm, hi.speed_rpm);
    let mid = Probe {
        speed_rpm,
        state: probe(speed_rpm)?,
    };
    let (left, right) = rayon::join(|| refine(lo, &mid, probe), || refine(&mid, hi, probe));
    let mut out = left?;
    out.push(mid);
    out.extend(right?);
    Ok(out)
}

/// A whole speed strictly inside (lo, hi), near its middle; `hi − lo > 1`.
fn whole_midpoint(lo: f64, hi: f64) -> f64 {
    let mid = (0.5 * (lo + hi)).floor();
    if mid > lo {
        mid
    } else {
        lo.floor() + 1.0
    }
}

/// Bands from contact flags at ascending speeds: a band opens at a speed with contact after
/// one without (or at the first speed) and closes at the last speed with contact before one
/// without (or at the last speed).
fn bands_of(speeds: &[(f64, bool)]) -> Vec<ContactBand> {
    let mut bands: Vec<ContactBand> = Vec::new();
    let mut open: Option<f64> = None;
    let mut last_contact = f64::NAN;
    for &(rpm, contact) in speeds {
        match (contact, open) {
            (true, None) => open = Some(rpm),
            (false, Some(from)) => {
                bands.push(ContactBand {
                    from_rpm: from,
                    to_rpm: last_contact,
                });
                open = None;
            }
            _ => {}
        }
        if contact {
            last_contact = rpm;
        }
    }
    if let Some(from) = open {
        bands.push(ContactBand {
            from_rpm: from,
            to_rpm: last_contact,
        });
    }
    bands
}

/// The critical rubbing speed n_c, the start of the first band (the lowest speed with contact),
/// and the sustained rubbing speed, the start of the band still open at `top_rpm` (MODEL.md
/// §5.3 step 4); `None` where there is no such band.
pub fn rubbing_speeds(bands: &[ContactBand], top_rpm: f64) -> (Option<f64>, Option<f64>) {
    let critical = bands.first().map(|b| b.from_rpm);
    let sustained = bands
        .last()
        .filter(|b| b.to_rpm == top_rpm)
        .map(|b| b.from_rpm);
    (critical, sustained)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A state that changes only through contact, for synthetic band layouts.
    fn state(contact: bool) -> PointState {
        PointState {
            regimes: vec![FilmRegime::Aerated],
            unstable: false,
            contact,
        }
    }

    #[test]
    fn bands_are_read_from_contact_flags_in_speed_order() {
        let f = |v: &[(f64, bool)]| bands_of(v);
        assert!(f(&[(1.0, false), (2.0, false)]).is_empty());
        assert_eq!(
            f(&[(1.0, true), (2.0, true), (3.0, false), (4.0, true)]),
            vec![
                ContactBand {
                    from_rpm: 1.0,
                    to_rpm: 2.0
                },
                ContactBand {
                    from_rpm: 4.0,
                    to_rpm: 4.0
                }
            ]
        );
        let bands = f(&[
            (1.0, false),
            (2.0, true),
            (3.0, false),
            (5.0, true),
            (6.0, true),
        ]);
        assert_eq!(rubbing_speeds(&bands, 6.0), (Some(2.0), Some(5.0)));
        assert_eq!(rubbing_speeds(&bands, 7.0), (Some(2.0), None));
        assert_eq!(rubbing_speeds(&[], 6.0), (None, None));
    }

    #[test]
    fn refinement_brackets_band_ends_to_one_rpm_and_finds_fold_bands() {
        // A synthetic pack: contact on [619.3, 626.2] (a fold band, where the film state also
        // changes at 626.6) and from 3277.4 on. The grid (every 100 rpm) sees only the second.
        let contact = |rpm: f64| (619.3..=626.2).contains(&rpm) || rpm >= 3277.4;
        let regime = |rpm: f64| {
            if rpm < 626.6 {
                FilmRegime::Ruptured
            } else {
                FilmRegime::Aerated
            }
        };
        let calls = AtomicUsize::new(0);
        let probe = |rpm: f64| {
            calls.fetch_add(1, Ordering::Relaxed);
            Ok(PointState {
                regimes: vec![regime(rpm)],
                unstable: false,
                contact: contact(rpm),
            })
        };
        let grid: Vec<Probe> = (1..=60)
            .map(|k| {
                let rpm = 100.0 * k as f64;
                Probe {
                    speed_rpm: rpm,
                    state: probe(rpm).unwrap(),
                }
            })
            .collect();
        calls.store(0, Ordering::Relaxed);
        let bands = contact_bands(&grid, &probe).unwrap();
        assert_eq!(bands.len(), 2, "{bands:?}");
        let (fold, high) = (bands[0], bands[1]);
        // The whole speeds a 1 rpm scan would report: 620–626 and from 3278.
        assert_eq!((fold.from_rpm, fold.to_rpm), (620.0, 626.0), "{fold:?}");
        assert_eq!(high.from_rpm, 3278.0);
        assert_eq!(high.to_rpm, 6000.0);
        assert_eq!(
            rubbing_speeds(&bands, 6000.0),
            (Some(fold.from_rpm), Some(high.from_rpm))
        );
        // Bisection, not a scan: a handful of probes per changing interval.
        assert!(
            calls.load(Ordering::Relaxed) <= 40,
            "{} probes",
            calls.load(Ordering::Relaxed)
        );
    }

    #[test]
    fn midpoints_are_whole_and_strictly_inside() {
        for (lo, hi) in [
            (600.0, 700.0),
            (619.0, 621.0),
            (0.5, 1.6),
            (99.9, 101.0),
            (1.2, 2.3),
        ] {
            let m = whole_midpoint(lo, hi);
            assert!(m > lo && m < hi && m.fract() == 0.0, "{lo} {hi} → {m}");
        }
    }

    #[test]
    fn equal_states_at_both_ends_are_not_refined() {
        let probe = |_: f64| -> Result<PointState, SweepError> { panic!("must not be probed") };
        let grid = [
            Probe {
                speed_rpm: 100.0,
                state: state(true),
            },
            Probe {
                speed_rpm: 200.0,
                state: state(true),
            },
        ];
        let bands = contact_bands(&grid, &probe).unwrap();
        assert_eq!(
            bands,
            vec![ContactBand {
                from_rpm: 100.0,
                to_rpm: 200.0
            }]
        );
    }
}
