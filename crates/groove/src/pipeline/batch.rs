//! Evaluation batches (issue 13): the unit in which a run asks for true-model evaluations, and
//! the unit a distributed run persists and hands to workers.
//!
//! A batch is plain data: its identity ([`BatchId`]: its position in the run, the stage and
//! step that ask for it, and the hash of its content), the detail and rubbing limits to
//! evaluate at, whether to sweep the comparison curve, and the designs as groove sources. With
//! the run's [`OptimizationRequest`](super::OptimizationRequest) (base design, θ⁰, objective
//! speeds, geometric limits) it fully determines its results ([`BatchResult`]), which is what
//! lets any worker evaluate it, any number of times, with the same answer.
//!
//! Both batches and results are serde types meant to be stored as JSON. Their numbers must
//! survive the round trip bit for bit: parse them with serde_json's `float_roundtrip` feature
//! (its default parser may be one unit in the last place off), and keep the JSON text as it is
//! (a PostgreSQL `jsonb` column turns −0.0 into 0).

use std::ops::Range;

use serde::{Deserialize, Serialize};
use wetclutch_engine::{Design, Grooves, InitialProfile, SweepError};

use super::fingerprint::Fingerprint;
use super::{CurvePoint, PipelineError};
use crate::metrics::{DesignMetrics, Detail, RubbingLimits};
use crate::variables::GrooveVector;

/// The step of a run that asks for a batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum BatchStep {
    /// The base design with its own grooves, at the reporting level (the first batch).
    Base,
    /// Direct mode: the radial preset, whose objectives give a stage its hypervolume reference.
    Reference,
    /// Surrogate mode: a stage's Latin-hypercube samples.
    Samples,
    /// Direct mode: one NSGA-II generation (1 is the initial population).
    Generation { generation: usize },
    /// The search's first front on the true model.
    Verification,
    /// Surrogate mode: the island GA's scalarised optima.
    Scalarised,
    /// The reporting sweep of a stage's served front.
    FrontReport,
    /// The reporting sweep of a stage's least-violating design, when none is feasible.
    FallbackReport,
    /// The knee (when there is one) against the base design, radial, spiral70 and random
    /// feasible samples, with their curves.
    Comparison,
}

impl BatchStep {
    /// Whether the step's evaluations count in the result's `true_evaluations` (all but the
    /// hypervolume reference of direct mode, which the pipeline never counted).
    pub fn counted(&self) -> bool {
        *self != BatchStep::Reference
    }

    fn encode(&self, h: &mut Fingerprint) {
        let (tag, generation) = match *self {
            BatchStep::Base => (0, 0),
            BatchStep::Reference => (1, 0),
            BatchStep::Samples => (2, 0),
            BatchStep::Generation { generation } => (3, generation),
            BatchStep::Verification => (4, 0),
            BatchStep::Scalarised => (5, 0),
            BatchStep::FrontReport => (6, 0),
            BatchStep::FallbackReport => (7, 0),
            BatchStep::Comparison => (8, 0),
        };
        h.u64(tag).usize(generation);
    }
}

/// The hash of a batch's content, written as 16 hexadecimal digits (JSON numbers above 2^53
/// do not survive every JSON reader).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ContentHash(pub u64);

impl std::fmt::Display for ContentHash {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:016x}", self.0)
    }
}

impl Serialize for ContentHash {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for ContentHash {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        if text.len() != 16 {
            return Err(serde::de::Error::custom(format!(
                "a content hash is 16 hexadecimal digits, got {text:?}"
            )));
        }
        u64::from_str_radix(&text, 16)
            .map(ContentHash)
            .map_err(|e| serde::de::Error::custom(format!("content hash {text:?}: {e}")))
    }
}

/// Who a batch is: the same run asks for the same batches, in the same order, with the same
/// content, every time it is executed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct BatchId {
    /// Position in the run: 0 for the first batch the run asks for (the base design).
    pub ordinal: usize,
    /// `base`, the stage's name (`structure`, `profile`, `joint`) or `comparison`.
    pub stage: String,
    pub step: BatchStep,
    /// Of everything else in the batch, this identity included.
    pub content_hash: ContentHash,
}

impl std::fmt::Display for BatchId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "batch {} ({} {:?}, content {})",
            self.ordinal, self.stage, self.step, self.content_hash
        )
    }
}

/// The grooves of one design of a batch; the rest of the design is the run's base design.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GrooveSource {
    /// The base design's own grooves (or its smooth plate).
    Base,
    /// The `radial` preset.
    Radial,
    /// The `spiral70` preset.
    Spiral70,
    /// The eight groove variables on the run's θ⁰.
    Variables(GrooveVector),
}

impl GrooveSource {
    /// `base` with the grooves of this source.
    pub fn design(&self, base: &Design, initial: &InitialProfile) -> Design {
        let mut design = base.clone();
        match self {
            GrooveSource::Base => {}
            GrooveSource::Radial => design.grooves = Some(Grooves::radial()),
            GrooveSource::Spiral70 => design.grooves = Some(Grooves::spiral70()),
            GrooveSource::Variables(v) => design.grooves = Some(v.grooves(initial)),
        }
        design
    }

    fn encode(&self, h: &mut Fingerprint) {
        match self {
            GrooveSource::Base => h.u64(0),
            GrooveSource::Radial => h.u64(1),
            GrooveSource::Spiral70 => h.u64(2),
            GrooveSource::Variables(v) => v.0.iter().fold(h.u64(3), |h, &x| h.f64(x)),
        };
    }
}

/// A batch of true-model evaluations (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluationBatch {
    pub id: BatchId,
    /// The detail every design is evaluated at (the run's formulation already applied).
    pub detail: Detail,
    /// The rubbing limits the designs' constraints are checked against.
    pub rubbing: RubbingLimits,
    /// Whether each design also gets its torque curve on the reporting grid (the comparison).
    pub curves: bool,
    pub designs: Vec<GrooveSource>,
}

impl EvaluationBatch {
    /// A batch with its content hash.
    pub(super) fn new(
        ordinal: usize,
        stage: &str,
        step: BatchStep,
        detail: Detail,
        rubbing: RubbingLimits,
        curves: bool,
        designs: Vec<GrooveSource>,
    ) -> Self {
        let mut batch = Self {
            id: BatchId {
                ordinal,
                stage: stage.to_string(),
                step,
                content_hash: ContentHash(0),
            },
            detail,
            rubbing,
            curves,
            designs,
        };
        batch.id.content_hash = batch.content_hash();
        batch
    }

    /// The hash of everything in the batch but the hash itself.
    pub fn content_hash(&self) -> ContentHash {
        let mut h = Fingerprint::new();
        h.usize(self.id.ordinal).str(&self.id.stage);
        self.id.step.encode(&mut h);
        h.u64(match self.detail {
            Detail::Search => 0,
            Detail::Report => 1,
        })
        .option_f64(self.rubbing.critical_min_rpm)
        .option_f64(self.rubbing.sustained_min_rpm)
        .option_f64(self.rubbing.transient_max_rpm);
        // Only a robust run's chance constraint adds to the encoding: every other batch keeps
        // the hash it always had.
        if let Some(p) = self.rubbing.sustained_probability_max {
            h.u64(1).f64(p);
        }
        h.u64(u64::from(self.curves)).usize(self.designs.len());
        for d in &self.designs {
            d.encode(&mut h);
        }
        ContentHash(h.finish())
    }

    /// Checks that the batch's content is the content its identity was made for.
    pub fn verify(&self) -> Result<(), PipelineError> {
        let actual = self.content_hash();
        if actual == self.id.content_hash {
            Ok(())
        } else {
            Err(mismatch(
                &self.id,
                format!("its content hashes to {actual}, not to its identity's hash"),
            ))
        }
    }

    pub fn len(&self) -> usize {
        self.designs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.designs.is_empty()
    }

    /// How many of the result's `true_evaluations` the batch accounts for.
    pub fn counted_evaluations(&self) -> usize {
        if self.id.step.counted() {
            self.len()
        } else {
            0
        }
    }

    /// The batch cut into consecutive parts of at most `max_len` designs each, as even as
    /// possible, for several workers to evaluate ([`super::evaluate_part`]); the parts'
    /// results, in any order, assemble into the batch's result ([`BatchResult::assemble`]).
    pub fn part_ranges(&self, max_len: usize) -> Vec<Range<usize>> {
        let n = self.len();
        let parts = n.div_ceil(max_len.max(1)).max(1);
        (0..parts)
            .map(|k| k * n / parts..(k + 1) * n / parts)
            .collect()
    }
}

/// Why the model did not evaluate a design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFailure {
    /// The engine's message.
    pub message: String,
    /// The design field the engine refused, when it refused the design as invalid.
    pub invalid_field: Option<String>,
    /// Why it refused that field.
    pub invalid_reason: Option<String>,
}

impl From<&SweepError> for ModelFailure {
    fn from(e: &SweepError) -> Self {
        let (invalid_field, invalid_reason) = match e {
            SweepError::Invalid(d) => (Some(d.field.clone()), Some(d.message.clone())),
            _ => (None, None),
        };
        Self {
            message: e.to_string(),
            invalid_field,
            invalid_reason,
        }
    }
}

impl ModelFailure {
    /// The error of a run that cannot continue without this design (the base design, the
    /// hypervolume reference, the comparison): the engine's own error for an invalid design,
    /// its message otherwise.
    pub fn into_error(self) -> PipelineError {
        match (self.invalid_field, self.invalid_reason) {
            (Some(field), Some(reason)) => PipelineError::Model(SweepError::Invalid(
                wetclutch_engine::DesignError::new(field, reason),
            )),
            _ => PipelineError::ModelFailed(self.message),
        }
    }
}

/// One design's figures, as a batch result holds them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluated {
    pub metrics: Result<DesignMetrics, ModelFailure>,
    /// The torque curve on the reporting grid, when the batch asks for curves and the model
    /// evaluated the design.
    pub curve: Option<Vec<CurvePoint>>,
}

/// Some consecutive designs of a batch, evaluated ([`super::evaluate_part`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatchPart {
    pub id: BatchId,
    /// Index in the batch of the first design of the part.
    pub start: usize,
    pub items: Vec<Evaluated>,
}

/// A whole batch, evaluated: one item per design, in the batch's order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatchResult {
    pub id: BatchId,
    pub items: Vec<Evaluated>,
}

impl BatchResult {
    /// The result of `batch` from its parts, in any order; they must cover it exactly.
    pub fn assemble(
        batch: &EvaluationBatch,
        mut parts: Vec<BatchPart>,
    ) -> Result<BatchResult, PipelineError> {
        parts.sort_by_key(|p| p.start);
        let mut items = Vec::with_capacity(batch.len());
        for part in parts {
            if part.id != batch.id {
                return Err(mismatch(
                    &batch.id,
                    format!("a part belongs to {}", part.id),
                ));
            }
            if part.start != items.len() {
                return Err(mismatch(
                    &batch.id,
                    format!(
                        "a part starts at design {} where {} designs are covered",
                        part.start,
                        items.len()
                    ),
                ));
            }
            items.extend(part.items);
        }
        let result = BatchResult {
            id: batch.id.clone(),
            items,
        };
        result.check_answers(batch)?;
        Ok(result)
    }

    /// Checks that this result answers `batch`: the same identity, one item per design, and
    /// items with the figures the batch asks for; then gives the items.
    pub fn answering(self, batch: &EvaluationBatch) -> Result<Vec<Evaluated>, PipelineError> {
        if self.id != batch.id {
            return Err(mismatch(
                &batch.id,
                format!(
                    "the result found for it answers {}: the run is not the one that stored it",
                    self.id
                ),
            ));
        }
        self.check_answers(batch)?;
        Ok(self.items)
    }

    fn check_answers(&self, batch: &EvaluationBatch) -> Result<(), PipelineError> {
        if self.items.len() != batch.len() {
            return Err(mismatch(
                &batch.id,
                format!("{} results for {} designs", self.items.len(), batch.len()),
            ));
        }
        let report = batch.detail == Detail::Report;
        for (i, item) in self.items.iter().enumerate() {
            if let Ok(m) = &item.metrics {
                if m.sweep.is_some() != report || item.curve.is_some() != batch.curves {
                    return Err(mismatch(
                        &batch.id,
                        format!("design {i} was not evaluated at the batch's detail"),
                    ));
                }
            }
        }
        Ok(())
    }
}

fn mismatch(id: &BatchId, reason: String) -> PipelineError {
    PipelineError::BatchMismatch {
        batch: id.to_string(),
        reason,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch(designs: usize) -> EvaluationBatch {
        EvaluationBatch::new(
            3,
            "joint",
            BatchStep::Generation { generation: 2 },
            Detail::Search,
            RubbingLimits {
                critical_min_rpm: None,
                sustained_min_rpm: Some(3000.0),
                transient_max_rpm: Some(25.0),
                sustained_probability_max: None,
            },
            false,
            (0..designs)
                .map(|i| GrooveSource::Variables(GrooveVector([i as f64; 8])))
                .collect(),
        )
    }

    #[test]
    fn parts_cover_the_batch_in_order_with_at_most_max_len_designs() {
        for (n, max_len) in [(64, 8), (64, 10), (7, 3), (1, 5), (5, 1), (40, 0)] {
            let ranges = batch(n).part_ranges(max_len);
            let sizes: Vec<usize> = ranges.iter().map(|r| r.len()).collect();
            assert_eq!(ranges.first().unwrap().start, 0);
            assert_eq!(ranges.last().unwrap().end, n);
            assert!(ranges.windows(2).all(|w| w[0].end == w[1].start));
            assert!(
                sizes.iter().all(|&s| s >= 1 && s <= max_len.max(1)),
                "{sizes:?}"
            );
            // As even as possible: sizes differ by one at most, with the fewest parts.
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(hi - lo <= 1, "{n} by {max_len}: {sizes:?}");
            assert_eq!(ranges.len(), n.div_ceil(max_len.max(1)));
        }
    }

    #[test]
    fn every_field_enters_the_content_hash() {
        let b = batch(4);
        b.verify().unwrap();
        let changed: Vec<EvaluationBatch> = vec![
            EvaluationBatch {
                detail: Detail::Report,
                ..b.clone()
            },
            EvaluationBatch {
                curves: true,
                ..b.clone()
            },
            EvaluationBatch {
                rubbing: RubbingLimits::default(),
                ..b.clone()
            },
            EvaluationBatch {
                designs: b.designs[..3].to_vec(),
                ..b.clone()
            },
            EvaluationBatch {
                designs: vec![GrooveSource::Radial; 4],
                ..b.clone()
            },
        ];
        for (i, c) in changed.iter().enumerate() {
            assert!(c.verify().is_err(), "change {i} goes unnoticed");
        }
        let mut other = b.clone();
        other.id.ordinal = 4;
        assert!(other.verify().is_err());
        other = b.clone();
        other.id.step = BatchStep::Generation { generation: 3 };
        assert!(other.verify().is_err());
        other = b.clone();
        other.id.stage = "profile".into();
        assert!(other.verify().is_err());
    }

    #[test]
    fn a_content_hash_is_written_as_sixteen_hex_digits() {
        let h = ContentHash(0x00ab_cdef_0123_4567);
        let json = serde_json::to_string(&h).unwrap();
        assert_eq!(json, "\"00abcdef01234567\"");
        assert_eq!(serde_json::from_str::<ContentHash>(&json).unwrap(), h);
        for bad in ["\"abc\"", "\"00abcdef0123456g\"", "12"] {
            assert!(serde_json::from_str::<ContentHash>(bad).is_err(), "{bad}");
        }
    }
}
