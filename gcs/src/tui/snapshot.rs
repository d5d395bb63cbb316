//! A rendered screen (a ratatui `Buffer`, e.g. from `TestBackend`) as a PNG picture, for the
//! README's screenshot: each cell drawn on a fixed grid in its colours, with the DejaVu font
//! the plots use.

use std::path::Path;

use heli_plot::FAMILY;
use plotters::prelude::*;
use plotters::style::Color as _;
use ratatui::buffer::Buffer;
use ratatui::style::{Color, Modifier};

const CELL_W: u32 = 9;
const CELL_H: u32 = 18;

const BACKGROUND: RGBColor = RGBColor(24, 26, 33);
const FOREGROUND: RGBColor = RGBColor(215, 218, 224);

fn rgb(c: Color, default: RGBColor) -> RGBColor {
    match c {
        Color::Reset => default,
        Color::Black => RGBColor(0, 0, 0),
        Color::Red => RGBColor(224, 82, 82),
        Color::Green => RGBColor(110, 200, 110),
        Color::Yellow => RGBColor(230, 200, 90),
        Color::Blue => RGBColor(90, 140, 235),
        Color::Magenta => RGBColor(200, 110, 210),
        Color::Cyan => RGBColor(90, 200, 215),
        Color::Gray => RGBColor(180, 180, 180),
        Color::DarkGray => RGBColor(110, 110, 110),
        Color::LightRed => RGBColor(255, 120, 120),
        Color::LightGreen => RGBColor(150, 235, 150),
        Color::LightYellow => RGBColor(255, 235, 140),
        Color::LightBlue => RGBColor(140, 180, 255),
        Color::LightMagenta => RGBColor(235, 150, 240),
        Color::LightCyan => RGBColor(150, 235, 245),
        Color::White => RGBColor(255, 255, 255),
        Color::Rgb(r, g, b) => RGBColor(r, g, b),
        Color::Indexed(i) => RGBColor(i, i, i),
    }
}

fn dim(c: RGBColor) -> RGBColor {
    RGBColor(c.0 / 2 + 20, c.1 / 2 + 20, c.2 / 2 + 20)
}

/// Write `buffer` as a PNG at `path`.
pub fn write_png(buffer: &Buffer, path: &Path) -> Result<(), String> {
    heli_plot::register_font()?;
    let area = buffer.area;
    let size = (
        u32::from(area.width) * CELL_W,
        u32::from(area.height) * CELL_H,
    );
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&BACKGROUND).map_err(|e| e.to_string())?;
    for y in 0..area.height {
        for x in 0..area.width {
            let cell = &buffer[(area.x + x, area.y + y)];
            let mut fg = rgb(cell.fg, FOREGROUND);
            let mut bg = rgb(cell.bg, BACKGROUND);
            if cell.modifier.contains(Modifier::REVERSED) {
                std::mem::swap(&mut fg, &mut bg);
            }
            if cell.modifier.contains(Modifier::DIM) {
                fg = dim(fg);
            }
            let (px, py) = (i32::from(x) * CELL_W as i32, i32::from(y) * CELL_H as i32);
            if bg != BACKGROUND {
                root.draw(&Rectangle::new(
                    [(px, py), (px + CELL_W as i32, py + CELL_H as i32)],
                    bg.filled(),
                ))
                .map_err(|e| e.to_string())?;
            }
            let symbol = cell.symbol();
            if symbol.trim().is_empty() {
                continue;
            }
            let weight = if cell.modifier.contains(Modifier::BOLD) {
                FontStyle::Bold
            } else {
                FontStyle::Normal
            };
            let style = (FAMILY, 15, weight).into_font().color(&fg);
            root.draw(&Text::new(symbol.to_string(), (px, py + 1), style))
                .map_err(|e| e.to_string())?;
        }
    }
    root.present().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::layout::Rect;
    use ratatui::style::Style;

    #[test]
    fn writes_a_png_of_the_grid_size() {
        let mut b = Buffer::empty(Rect::new(0, 0, 12, 3));
        b.set_string(0, 0, "heli-gcs ε ⠿", Style::new().fg(Color::Cyan));
        b.set_string(0, 1, "ARMED", Style::new().fg(Color::Red).bold().reversed());
        let dir = std::env::temp_dir().join(format!("heli-gcs-snap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("s.png");
        write_png(&b, &path).expect("png");
        let bytes = std::fs::read(&path).expect("read");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR width and height.
        assert_eq!(
            u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]),
            12 * CELL_W
        );
        assert_eq!(
            u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]),
            3 * CELL_H
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
