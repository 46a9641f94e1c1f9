#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

/// The family name under which the embedded font is registered; use it in text styles.
pub const FONT: &str = "sans-serif";

/// The whole drawing area of a figure.
pub type Root<DB> = DrawingArea<DB, Shift>;

/// A picture that draws itself on any plotters backend. [`write_figure`] fills the area white
/// before and presents it after.
pub trait Figure {
    /// Draws the whole figure on `root`; errors are the backend's message ([`message`]).
    fn draw<DB: DrawingBackend>(&self, root: &Root<DB>) -> Result<(), String>;
}

/// The text of a drawing error, for `map_err(message)` in a [`Figure`]'s drawing.
pub fn message<E: std::error::Error + Send + Sync>(error: DrawingAreaErrorKind<E>) -> String {
    error.to_string()
}

/// Draws `figure` to `path` at `size` pixels: SVG when the extension is `.svg` (any case),
/// PNG otherwise. Registers the embedded font on first use.
pub fn write_figure(
    figure: &impl Figure,
    path: impl AsRef<Path>,
    size: (u32, u32),
) -> Result<(), String> {
    let path = path.as_ref();
    register_font()?;
    let svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    if svg {
        draw_and_present(figure, SVGBackend::new(path, size).into_drawing_area())
    } else {
        draw_and_present(figure, BitMapBackend::new(path, size).into_drawing_area())
    }
}

/// Draws and writes out: without an explicit `present` the file is written on drop, where an
/// error is lost.
fn draw_and_present<DB: DrawingBackend>(
    figure: &impl Figure,
    root: Root<DB>,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(message)?;
    figure.draw(&root)?;
    root.present().map_err(|e| e.to_string())
}

fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT)
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("the embedded font could not be parsed".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Square;

    impl Figure for Square {
        fn draw<DB: DrawingBackend>(&self, root: &Root<DB>) -> Result<(), String> {
            root.draw(&Rectangle::new([(10, 10), (30, 30)], RED.filled()))
                .map_err(message)?;
            root.draw(&Text::new("label", (40, 40), (FONT, 16)))
                .map_err(message)
        }
    }

    #[test]
    fn writes_png_and_svg_by_extension() {
        let dir = std::env::temp_dir().join(format!("slam-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let png = dir.join("square.png");
        write_figure(&Square, &png, (64, 48)).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let svg = dir.join("square.SVG");
        write_figure(&Square, &svg, (64, 48)).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.starts_with("<svg") && text.contains("label"));
        assert!(write_figure(&Square, dir.join("no/such/dir.png"), (64, 48)).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
