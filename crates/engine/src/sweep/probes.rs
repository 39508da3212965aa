//! What the band search asks of a pack (docs/model.md §5.3 step 4) and the contact-only searches
//! of §7's transient-contact guard: signatures without simulating, contact flags, and the
//! band search's view of a pack.

use super::pack::PlateAtSpeed;
use super::Pack;
use super::{sorted_speeds, SweepObserver};
use crate::bands::{
    contact_bands, transient_width, transient_width_at_least, ContactBand, ContactState, Probe,
    Prober, Signature,
};
use crate::design::RubPath;
use crate::dynamics::Detail;
use crate::error::{DesignError, SweepError};
use crate::film::FilmRegime;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

impl Pack {
    /// The contact flag alone at `rpm` (docs/model.md §5.3), as the band search computes it: equal
    /// to [`Self::evaluate`]'s, but a simulated plate stops at its first contact of the last
    /// half.
    pub fn touches(&self, rpm: f64) -> Result<bool, SweepError> {
        self.contact_probe(rpm).map(|(touches, _)| touches)
    }

    /// [`Self::touches`] and the number of plates it simulated.
    fn contact_probe(&self, rpm: f64) -> Result<(bool, usize), SweepError> {
        if !(rpm.is_finite() && rpm > 0.0) {
            return Err(DesignError::new("speed_rpm", "must be a positive finite speed").into());
        }
        let conditions = self.conditions(rpm);
        let mut simulated = 0;
        for p in &self.plates {
            let response = self.plate_at(p, conditions, Detail::ContactOnly).response;
            simulated += usize::from(response.rub_path == RubPath::Simulated);
            if response.contact {
                return Ok((true, simulated));
            }
        }
        Ok((false, simulated))
    }

    /// The band search's signature at `rpm` without simulating (docs/model.md §5.3 step 4).
    pub(super) fn signature(&self, rpm: f64) -> Signature {
        let conditions = self.conditions(rpm);
        let mut signature = SignatureBuilder::new(self.plates.len());
        for plate in &self.plates {
            signature.add(&self.plate_at(plate, conditions, Detail::NoSimulation));
        }
        signature.finish()
    }
}

/// Speeds the guard's scan probes at a time ([`Pack::transient_contact_width`]): enough to keep
/// two cores busy on one design, few enough to stop soon after a wide fold band.
const GUARD_CHUNK: usize = 4;

/// W_t as far as a guard needs it ([`Pack::transient_contact_width`]) [rpm].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TransientWidth {
    /// From the refined bands.
    Exact(f64),
    /// A lower bound from the grid alone, above the guard's limit.
    AtLeast(f64),
}

impl TransientWidth {
    /// The width, or its lower bound.
    pub fn rpm(self) -> f64 {
        match self {
            TransientWidth::Exact(w) | TransientWidth::AtLeast(w) => w,
        }
    }
}

impl Pack {
    /// The contact bands of a sweep of `speeds_rpm` (docs/model.md §5.3 step 4) without the
    /// torques: every speed is probed for its film states, stability and contact flag alone (a
    /// periodic orbit of step 3b where one is accepted, as in the sweep; otherwise a simulated
    /// plate stops at its first contact of the last half), then the band search runs as in
    /// [`Self::sweep`]. A band's ends come from the same refinement, so the bands are those of
    /// the sweep (checked over the presets and random designs in the tests); it costs a fraction
    /// of the sweep where the plate rubs over wide bands, because a touching point is known
    /// after its first contact.
    pub fn contact_bands(
        &self,
        speeds_rpm: &[f64],
        observer: &dyn SweepObserver,
    ) -> Result<Vec<ContactBand>, SweepError> {
        let grid = self.contact_only_grid(speeds_rpm, observer)?;
        contact_bands(&grid, &PackProber::new(self, observer))
    }

    /// W_t of a sweep of `speeds_rpm` (docs/model.md §7, the transient-contact guard), computed
    /// no further than a guard of `limit_rpm` needs, given the sweep's sustained rubbing speed
    /// ([`Self::sustained_rubbing_speed`] on the same speeds): the grid is probed contact-only
    /// from the lowest speed up, a few speeds at a time in parallel, and as soon as the probes
    /// so far bound W_t above the limit ([`transient_width_at_least`]) that bound is the answer
    /// ([`TransientWidth::AtLeast`]: the design fails the guard whatever the rest adds);
    /// otherwise the bands of [`Self::contact_bands`] give it exactly. The fold bands lie at low
    /// speed, so a design that fails the guard is known before the grid's costly unstable speeds
    /// above them are simulated, and before any refinement, which is most of a band search's
    /// cost; the guard pays for the whole search only near its limit.
    pub fn transient_contact_width(
        &self,
        speeds_rpm: &[f64],
        limit_rpm: f64,
        sustained_rpm: Option<f64>,
        observer: &dyn SweepObserver,
    ) -> Result<TransientWidth, SweepError> {
        let speeds = sorted_speeds(speeds_rpm)?;
        let mut grid: Vec<Probe> = Vec::with_capacity(speeds.len());
        for chunk in speeds.chunks(GUARD_CHUNK) {
            grid.extend(self.contact_only_probes(chunk, observer)?);
            let bound = transient_width_at_least(&grid, sustained_rpm);
            if bound > limit_rpm {
                return Ok(TransientWidth::AtLeast(bound));
            }
        }
        let top = grid[grid.len() - 1].speed_rpm;
        let bands = contact_bands(&grid, &PackProber::new(self, observer))?;
        Ok(TransientWidth::Exact(transient_width(&bands, top)))
    }

    /// The sorted grid of [`Self::contact_bands`], probed in parallel.
    fn contact_only_grid(
        &self,
        speeds_rpm: &[f64],
        observer: &dyn SweepObserver,
    ) -> Result<Vec<Probe>, SweepError> {
        self.contact_only_probes(&sorted_speeds(speeds_rpm)?, observer)
    }

    /// Contact-only probes of `speeds` (sorted), in parallel, in their order.
    fn contact_only_probes(
        &self,
        speeds: &[f64],
        observer: &dyn SweepObserver,
    ) -> Result<Vec<Probe>, SweepError> {
        speeds
            .par_iter()
            .map(|&rpm| {
                if observer.cancelled() {
                    return Err(SweepError::Cancelled);
                }
                Ok(self.contact_only_probe(rpm))
            })
            .collect()
    }

    /// A grid probe of [`Self::contact_bands`]: the signature and the contact flag from one
    /// contact-only evaluation of every plate.
    fn contact_only_probe(&self, rpm: f64) -> Probe {
        let conditions = self.conditions(rpm);
        let mut signature = SignatureBuilder::new(self.plates.len());
        let mut touches = false;
        for plate in &self.plates {
            let at = self.plate_at(plate, conditions, Detail::ContactOnly);
            touches |= at.response.contact;
            signature.add(&at);
        }
        let mut probe = Probe::new(rpm, signature.finish());
        probe.contact = Some(touches);
        probe
    }
}

/// The band search's view of a pack, polling the sweep's cancellation before every probe and
/// counting the simulations its contact probes run.
pub(super) struct PackProber<'a> {
    pack: &'a Pack,
    observer: &'a dyn SweepObserver,
    pub(super) simulations: AtomicUsize,
}

impl<'a> PackProber<'a> {
    pub(super) fn new(pack: &'a Pack, observer: &'a dyn SweepObserver) -> Self {
        Self {
            pack,
            observer,
            simulations: AtomicUsize::new(0),
        }
    }

    fn check(&self) -> Result<(), SweepError> {
        if self.observer.cancelled() {
            Err(SweepError::Cancelled)
        } else {
            Ok(())
        }
    }
}

impl Prober for PackProber<'_> {
    fn signature(&self, rpm: f64) -> Result<Signature, SweepError> {
        self.check()?;
        Ok(self.pack.signature(rpm))
    }

    fn touches(&self, rpm: f64) -> Result<bool, SweepError> {
        self.check()?;
        let (touches, simulated) = self.pack.contact_probe(rpm)?;
        self.simulations.fetch_add(simulated, Ordering::Relaxed);
        Ok(touches)
    }
}

/// Collects a pack's [`Signature`] plate by plate: every gap's film state, any plate unstable,
/// and contact known without simulating when some plate is known to touch (the pack then
/// touches), or when no plate needed the simulation (a plate solved by step 3b's periodic orbit
/// counts as needing it, as in pass 1, which does not shoot).
pub(super) struct SignatureBuilder {
    regimes: Vec<FilmRegime>,
    unstable: bool,
    touches: bool,
    needs_simulation: bool,
}

impl SignatureBuilder {
    pub(super) fn new(plates: usize) -> Self {
        Self {
            regimes: Vec::with_capacity(2 * plates),
            unstable: false,
            touches: false,
            needs_simulation: false,
        }
    }

    pub(super) fn add(&mut self, at: &PlateAtSpeed) {
        self.regimes.extend([at.lower.regime, at.upper.regime]);
        self.unstable |= at.response.unstable;
        // A periodic orbit's flag is not known without simulating either: pass 1 of the band
        // search does not shoot (docs/model.md §5.3 step 3b), so its probes at the speeds
        // around an orbit need the simulation, and a grid point's signature must read alike or
        // every orbit among unsimulated neighbours would be a change to refine and simulate.
        if matches!(
            at.response.rub_path,
            RubPath::Simulated | RubPath::PeriodicOrbit
        ) {
            self.needs_simulation = true;
        } else {
            self.touches |= at.response.contact;
        }
    }

    pub(super) fn finish(self) -> Signature {
        Signature {
            regimes: self.regimes,
            unstable: self.unstable,
            contact: if self.touches || !self.needs_simulation {
                ContactState::Known(self.touches)
            } else {
                ContactState::NeedsSimulation
            },
        }
    }
}
