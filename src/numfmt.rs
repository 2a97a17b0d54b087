//! Number formatting for the human-readable output of the commands.

/// `x` with `digits` significant digits: plain notation for moderate magnitudes, else
/// scientific; trailing zeros dropped (the `%g` of C).
pub fn sig(x: f64, digits: usize) -> String {
    let exp = if x == 0.0 {
        0
    } else {
        x.abs().log10().floor() as i32
    };
    if (-4..15).contains(&exp) {
        let decimals = (digits as i32 - 1 - exp).max(0) as usize;
        let text = format!("{x:.decimals$}");
        if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            text
        }
    } else {
        format!("{x:.prec$e}", prec = digits - 1)
    }
}
