//! Colour maps for particle fields. Rerun has no colormap for points, so colours are computed
//! here (and reused by the picture export).

/// Anchor colours of the "viridis" map (matplotlib), at equal spacing from 0 to 1.
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 44, 122],
    [59, 81, 139],
    [44, 113, 142],
    [33, 144, 141],
    [39, 173, 129],
    [92, 200, 99],
    [170, 220, 50],
    [253, 231, 37],
];

/// Viridis at `t` ∈ [0, 1] (clamped), as RGBA.
pub fn viridis(t: f64) -> [u8; 4] {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |k: usize| (a[k] as f64 + (b[k] as f64 - a[k] as f64) * f).round() as u8;
    [mix(0), mix(1), mix(2), 255]
}

/// Humidity colour: dry (h_b) dark purple, wet (h0) yellow.
pub fn humidity_color(h: f64, h_boundary: f64, h0: f64) -> [u8; 4] {
    let span = (h0 - h_boundary).max(1e-12);
    viridis((h - h_boundary) / span)
}

/// Stress colour: blue in compression, white at zero, red in tension, saturating at ±`scale`.
pub fn stress_color(stress: f64, scale: f64) -> [u8; 4] {
    let t = if stress.is_finite() { (stress / scale.max(1e-12)).clamp(-1.0, 1.0) } else { 0.0 };
    let fade = |full: u8| (255.0 + (full as f64 - 255.0) * t.abs()).round() as u8;
    if t >= 0.0 {
        [255, fade(40), fade(30), 255]
    } else {
        [fade(30), fade(80), 255, 255]
    }
}

/// Phase colours: mortar grey, ITZ orange, aggregate dark blue-grey.
pub fn phase_color(phase: u8) -> [u8; 4] {
    match phase {
        0 => [190, 190, 185, 255],
        1 => [230, 140, 40, 255],
        _ => [70, 80, 100, 255],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_and_clamping() {
        assert_eq!(viridis(0.0), [68, 1, 84, 255]);
        assert_eq!(viridis(1.0), [253, 231, 37, 255]);
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_ne!(humidity_color(0.6, 0.45, 1.0), humidity_color(0.9, 0.45, 1.0));
    }
}
