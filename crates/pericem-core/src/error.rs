//! Error type of the core. Every failure that a caller can act on is a variant with a
//! message that names the offending field or the numerical condition.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum PericemError {
    /// Invalid input: names the field and what is allowed.
    #[error("invalid input: {field}: {message}")]
    Input { field: String, message: String },
    /// The sparse factorization found a non-positive pivot.
    #[error("tangent is not positive definite ({0})")]
    NotPositiveDefinite(String),
    /// Internal failure of the linear algebra backend.
    #[error("linear algebra failure: {0}")]
    LinearAlgebra(String),
    /// JSON specification could not be parsed.
    #[error("specification error: {0}")]
    Spec(String),
    /// An array that grows with the problem could not be allocated (`memory.rs`): names
    /// the array and the bytes asked for (0 where the size is not known: faer's symbolic
    /// analysis), so the caller can shrink the problem. The binding raises it as
    /// Python's `MemoryError`.
    #[error("out of memory: could not allocate {} for {what}; use a coarser spacing or a smaller body", format_bytes(*.bytes))]
    OutOfMemory { what: String, bytes: usize },
}

pub type Result<T> = std::result::Result<T, PericemError>;

pub(crate) fn input_err<T>(field: &str, message: impl Into<String>) -> Result<T> {
    Err(PericemError::Input {
        field: field.to_string(),
        message: message.into(),
    })
}

/// `bytes` for a message: exact below 1 KiB, else in KiB, MiB, GiB or TiB with three
/// decimals and the exact count (e.g. `1.500 GiB (1610612736 bytes)`).
/// 0 (an unknown size) is `the memory`.
pub fn format_bytes(bytes: usize) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if bytes == 0 {
        return "the memory".into();
    }
    if bytes < 1024 {
        return format!("{bytes} bytes");
    }
    let mut v = bytes as f64 / 1024.0;
    let mut k = 0;
    while v >= 1024.0 && k + 1 < UNITS.len() {
        v /= 1024.0;
        k += 1;
    }
    format!("{v:.3} {} ({bytes} bytes)", UNITS[k])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_memory_names_the_array_and_its_size() {
        let e = PericemError::OutOfMemory {
            what: "the bond list".into(),
            bytes: 3 << 30,
        };
        let m = e.to_string();
        assert!(
            m.starts_with("out of memory: could not allocate 3.000 GiB (3221225472 bytes) for the bond list"),
            "{m}"
        );
        assert_eq!(format_bytes(12), "12 bytes");
        assert_eq!(format_bytes(0), "the memory");
        assert_eq!(format_bytes(1536), "1.500 KiB (1536 bytes)");
    }
}
