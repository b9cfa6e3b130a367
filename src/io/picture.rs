//! Picture encoders: PNG, and SVG (the raster embedded, with a legend as text).

use base64::Engine;

use crate::render::{Canvas, GOAL, MARK, PATH, UNSAFE};

/// Encodes a canvas as PNG bytes.
pub fn png_bytes(canvas: &Canvas) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, canvas.width as u32, canvas.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // Writing into a Vec cannot fail for a well-formed canvas.
        let mut writer = enc.write_header().expect("PNG header into memory");
        writer
            .write_image_data(&canvas.pixels)
            .expect("PNG data into memory");
    }
    out
}

/// An SVG document with the raster embedded and a caption and legend below it.
pub fn svg_document(canvas: &Canvas, caption: &str) -> String {
    let png = base64::engine::general_purpose::STANDARD.encode(png_bytes(canvas));
    let (w, h) = (canvas.width, canvas.height);
    let hex = |c: [u8; 3]| format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
    let legend = [
        ("goal", hex(GOAL)),
        ("unsafe", hex(UNSAFE)),
        ("trajectory", hex(PATH)),
        ("counterexample", hex(MARK)),
    ];
    let mut items = String::new();
    for (k, (name, colour)) in legend.iter().enumerate() {
        let x = 10 + k * 150;
        items += &format!(
            r#"<rect x="{x}" y="{}" width="14" height="14" fill="{colour}"/><text x="{}" y="{}" font-family="sans-serif" font-size="14">{name}</text>"#,
            h + 30,
            x + 20,
            h + 42
        );
    }
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{}" viewBox="0 0 {w} {}">
<image width="{w}" height="{h}" href="data:image/png;base64,{png}"/>
<text x="10" y="{}" font-family="sans-serif" font-size="14">{}</text>
{items}
</svg>
"#,
        h + 60,
        h + 60,
        h + 18,
        xml_escape(caption)
    )
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
