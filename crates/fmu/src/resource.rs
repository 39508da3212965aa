//! The table as the FMU carries it in `resources/` (read at instantiation): a line-oriented
//! text, one named row per line, numbers in Rust's shortest round-trip form, so that reading
//! gives back the same bits. `fingerprint` names a table in the FMU's GUID.

use crate::table::{DragTable, TableError};

/// The first line: format name and version.
const HEADER: &str = "wetclutch-drag-table 1";

/// The rows in the order they are written and read.
const ROWS: [&str; 6] = [
    "speeds_rpm",
    "temperatures_c",
    "flows_l_min",
    "torque_nm",
    "power_loss_w",
    "in_contact",
];

impl DragTable {
    /// The resource text: the header, then `name v1 v2 …` per row (`in_contact` as 0/1; an
    /// empty `flows_l_min` row for no flow axis).
    pub fn to_resource(&self) -> String {
        let numbers = |v: &[f64]| v.iter().map(|x| format!(" {x}")).collect::<String>();
        let flags = self
            .in_contact
            .iter()
            .map(|&c| if c { " 1" } else { " 0" })
            .collect::<String>();
        let rows = [
            numbers(&self.speeds_rpm),
            numbers(&self.temperatures_c),
            numbers(&self.flows_l_min),
            numbers(&self.torque_nm),
            numbers(&self.power_loss_w),
            flags,
        ];
        let mut text = format!("{HEADER}\n");
        for (name, values) in ROWS.iter().zip(rows) {
            text.push_str(name);
            text.push_str(&values);
            text.push('\n');
        }
        text
    }

    /// Reads [`DragTable::to_resource`]'s text and validates the table.
    pub fn from_resource(text: &str) -> Result<Self, TableError> {
        let mut lines = text.lines();
        if lines.next() != Some(HEADER) {
            return Err(TableError::Resource {
                line: 1,
                message: format!("expected `{HEADER}`"),
            });
        }
        let mut rows: Vec<Vec<f64>> = Vec::with_capacity(ROWS.len());
        for (i, name) in ROWS.iter().enumerate() {
            let line = i + 2;
            let mut words = lines.next().unwrap_or("").split_ascii_whitespace();
            if words.next() != Some(name) {
                return Err(TableError::Resource {
                    line,
                    message: format!("expected the row `{name}`"),
                });
            }
            let values = words
                .map(|w| {
                    w.parse::<f64>().map_err(|_| TableError::Resource {
                        line,
                        message: format!("{name}: `{w}` is not a number"),
                    })
                })
                .collect::<Result<Vec<f64>, _>>()?;
            rows.push(values);
        }
        if lines.any(|l| !l.trim().is_empty()) {
            return Err(TableError::Resource {
                line: ROWS.len() + 2,
                message: "unexpected text after the last row".to_string(),
            });
        }
        let contact = rows.pop().unwrap_or_default();
        let in_contact = contact
            .iter()
            .map(|&v| {
                if v == 0.0 || v == 1.0 {
                    Ok(v == 1.0)
                } else {
                    Err(TableError::Resource {
                        line: ROWS.len() + 1,
                        message: format!("in_contact: `{v}` is neither 0 nor 1"),
                    })
                }
            })
            .collect::<Result<Vec<bool>, _>>()?;
        let mut rows = rows.into_iter();
        let mut next = || rows.next().unwrap_or_default();
        let table = DragTable {
            speeds_rpm: next(),
            temperatures_c: next(),
            flows_l_min: next(),
            torque_nm: next(),
            power_loss_w: next(),
            in_contact,
        };
        table.validate()?;
        Ok(table)
    }
}

/// The FMU's GUID for a resource text: its 128-bit FNV-1a hash as `{8-4-4-4-12}` hex. The
/// binary recomputes it from the resource it reads and refuses a table that is not the one
/// its modelDescription.xml was written for.
pub fn fingerprint(resource: &str) -> String {
    const OFFSET: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013b;
    let h = resource
        .bytes()
        .fold(OFFSET, |h, b| (h ^ u128::from(b)).wrapping_mul(PRIME));
    let hex = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}
