//! The lab's charts as a library: the `mass-spring-lab` binary draws `docs/lab/` with them, and
//! `mass-spring tune` draws a scene's own work-precision diagram in the same look.

pub mod charts;

/// Registers the font every chart is written in (DejaVu Sans, shipped in `assets/fonts/`: no
/// system font library is needed). Call once before drawing.
pub fn register_font() -> Result<(), String> {
    plotters::style::register_font(
        "sans-serif",
        plotters::style::FontStyle::Normal,
        include_bytes!("../../../assets/fonts/DejaVuSans.ttf"),
    )
    .map_err(|_| "cannot load the chart font".to_string())
}
