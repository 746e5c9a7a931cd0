//! A spec's floats reach the core exactly (docs/DECISIONS.md, "JSON floats reach the core
//! exactly"): serde_json's `float_roundtrip` parser is on, so the shortest round-trip text
//! of a double (what Python's `json.dumps` and Rust's `{}` both write) parses back to the
//! same bits. Without the feature about a tenth of such values in [0.01, 0.1) came back
//! one ulp off, so this test fails on a build without it.

use pericem_core::physics::properties::Linear;

/// SplitMix64: a fixed, dependency-free stream of test values.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[test]
fn shortest_round_trip_text_parses_to_the_same_bits() {
    let mut s = 15u64;
    let mut checked = 0usize;
    for decade in -6..=3 {
        let lo = 10f64.powi(decade);
        for _ in 0..20_000 {
            let u = (splitmix(&mut s) >> 11) as f64 / (1u64 << 53) as f64; // [0, 1)
            let pristine = lo * (1.0 + 9.0 * u);
            let change = -0.5 * pristine * u;
            let text = format!("{{\"pristine\": {pristine}, \"change\": {change}}}");
            let got: Linear = serde_json::from_str(&text).expect("valid JSON");
            assert_eq!(got.pristine.to_bits(), pristine.to_bits(), "{text}");
            assert_eq!(got.change.to_bits(), change.to_bits(), "{text}");
            checked += 1;
        }
    }
    assert_eq!(checked, 200_000);
}
