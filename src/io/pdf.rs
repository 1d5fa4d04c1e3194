//! A small page writer for Plumb's PDF documents (the certificate): A4 pages, text in
//! DejaVu Sans (regular and bold, embedded as subsets, with a `ToUnicode` map so that the
//! text can be searched and extracted), lines, rectangles, circles and PNG images.
//!
//! Coordinates are in points (1/72 in) from the page's **top** left corner, y downwards, as
//! one lays out a page; the writer turns them into PDF's bottom-up space. The document is
//! written by `pdf-writer`, the fonts subset by `subsetter`, glyphs and metrics read by
//! `skrifa`.

use std::collections::BTreeMap;

use pdf_writer::types::{CidFontType, FontFlags, SystemInfo, UnicodeCmap};
use pdf_writer::{Content, Filter, Finish, Name, Pdf, Rect, Ref, Str, TextStr};
use skrifa::instance::{LocationRef, Size};
use skrifa::{FontRef, MetadataProvider};

/// A4 in points.
pub const PAGE_WIDTH: f32 = 595.276;
pub const PAGE_HEIGHT: f32 = 841.89;

const REGULAR: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const BOLD: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-Bold.ttf");

/// An RGB colour, each part 0–1.
pub type Rgb = [f32; 3];
pub const BLACK: Rgb = [0.0, 0.0, 0.0];
pub const GREY: Rgb = [0.42, 0.42, 0.45];
pub const LIGHT: Rgb = [0.86, 0.87, 0.89];

/// Which face of the font.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Face {
    Regular,
    Bold,
}

/// Where a text's x lies: its start, its end or its middle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    Left,
    Right,
    Center,
}

/// One face: the font file, its glyphs used so far (old glyph → new glyph in the subset)
/// and each new glyph's character and advance (per 1000 units of the em).
struct FaceState {
    data: &'static [u8],
    bold: bool,
    remapper: subsetter::GlyphRemapper,
    used: BTreeMap<u16, (char, f32)>,
    advances: Vec<f32>,
    charmap: BTreeMap<char, u16>,
    ascent: f32,
    descent: f32,
    cap_height: f32,
    bbox: [f32; 4],
}

impl FaceState {
    fn new(data: &'static [u8], bold: bool) -> Result<Self, String> {
        let font = FontRef::new(data).map_err(|e| format!("the embedded font does not parse: {e}"))?;
        let metrics = font.metrics(Size::unscaled(), LocationRef::default());
        let glyphs = font.glyph_metrics(Size::unscaled(), LocationRef::default());
        let upem = f32::from(metrics.units_per_em.max(1));
        let advances = (0..metrics.glyph_count)
            .map(|g| glyphs.advance_width(skrifa::GlyphId::new(u32::from(g))).unwrap_or(0.0) * 1000.0 / upem)
            .collect();
        let charmap = font
            .charmap()
            .mappings()
            .filter_map(|(c, g)| Some((char::from_u32(c)?, u16::try_from(g.to_u32()).ok()?)))
            .collect();
        let b = metrics.bounds.unwrap_or_default();
        let k = 1000.0 / upem;
        let mut remapper = subsetter::GlyphRemapper::new();
        remapper.remap(0); // .notdef stays glyph 0
        Ok(Self {
            data,
            bold,
            remapper,
            used: BTreeMap::new(),
            advances,
            charmap,
            ascent: metrics.ascent * k,
            descent: metrics.descent * k,
            cap_height: metrics.cap_height.unwrap_or(metrics.ascent * 0.7) * k,
            bbox: [b.x_min * k, b.y_min * k, b.x_max * k, b.y_max * k],
        })
    }

    fn glyph(&self, c: char) -> u16 {
        self.charmap.get(&c).copied().unwrap_or(0)
    }

    /// The width of `text` at `size` points.
    fn width(&self, text: &str, size: f32) -> f32 {
        text.chars().map(|c| self.advances.get(usize::from(self.glyph(c))).copied().unwrap_or(0.0)).sum::<f32>() * size
            / 1000.0
    }

    /// `text` as the subset's 2-byte glyph codes, remembering each glyph used.
    fn encode(&mut self, text: &str) -> Vec<u8> {
        let mut out = Vec::with_capacity(text.len() * 2);
        for c in text.chars() {
            let old = self.glyph(c);
            let new = self.remapper.remap(old);
            let advance = self.advances.get(usize::from(old)).copied().unwrap_or(0.0);
            self.used.entry(new).or_insert((c, advance));
            out.extend_from_slice(&new.to_be_bytes());
        }
        out
    }
}

/// A PNG image to place on a page: 8-bit RGB and its alpha, as the file held them.
#[derive(Debug, Clone)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    rgb: Vec<u8>,
    alpha: Option<Vec<u8>>,
}

impl Image {
    /// Decode a PNG file's bytes (any bit depth and colour type).
    pub fn png(bytes: &[u8]) -> Result<Self, String> {
        let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = decoder.read_info().map_err(|e| format!("not a PNG image: {e}"))?;
        let size = reader.output_buffer_size().ok_or("the PNG image is too large")?;
        let mut buf = vec![0; size];
        let info = reader.next_frame(&mut buf).map_err(|e| format!("the PNG image cannot be decoded: {e}"))?;
        let buf = &buf[..info.buffer_size()];
        let n = (info.width as usize) * (info.height as usize);
        let (rgb, alpha): (Vec<u8>, Option<Vec<u8>>) = match info.color_type {
            png::ColorType::Rgb => (buf.to_vec(), None),
            png::ColorType::Rgba => (
                buf.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
                Some(buf.chunks_exact(4).map(|p| p[3]).collect()),
            ),
            png::ColorType::Grayscale => (buf.iter().flat_map(|g| [*g, *g, *g]).collect(), None),
            png::ColorType::GrayscaleAlpha => (
                buf.chunks_exact(2).flat_map(|p| [p[0], p[0], p[0]]).collect(),
                Some(buf.chunks_exact(2).map(|p| p[1]).collect()),
            ),
            png::ColorType::Indexed => return Err("the PNG image's palette was not expanded".into()),
        };
        if rgb.len() != 3 * n {
            return Err("the PNG image's size does not match its pixels".into());
        }
        Ok(Self { width: info.width, height: info.height, rgb, alpha })
    }
}

/// A document being laid out: its pages' drawing operations, the fonts' glyphs used and
/// the images placed.
pub struct Document {
    title: String,
    faces: [FaceState; 2],
    pages: Vec<Content>,
    /// Per page, the images drawn on it (index into `images`).
    page_images: Vec<Vec<usize>>,
    images: Vec<Image>,
}

fn face_name(face: Face) -> Name<'static> {
    match face {
        Face::Regular => Name(b"F1"),
        Face::Bold => Name(b"F2"),
    }
}

/// A shape's colours: its fill and outline (a thin line).
fn colours(c: &mut Content, fill: Option<Rgb>, stroke: Option<Rgb>) {
    c.set_line_width(0.6);
    if let Some(f) = fill {
        c.set_fill_rgb(f[0], f[1], f[2]);
    }
    if let Some(s) = stroke {
        c.set_stroke_rgb(s[0], s[1], s[2]);
    }
}

/// Fill and/or outline the path just drawn.
fn paint(c: &mut Content, fill: Option<Rgb>, stroke: Option<Rgb>) {
    match (fill, stroke) {
        (Some(_), Some(_)) => c.fill_nonzero_and_stroke(),
        (Some(_), None) => c.fill_nonzero(),
        (None, _) => c.stroke(),
    };
}

fn zlib(bytes: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    let _ = e.write_all(bytes);
    e.finish().unwrap_or_default()
}

impl Document {
    pub fn new(title: &str) -> Result<Self, String> {
        Ok(Self {
            title: title.into(),
            faces: [FaceState::new(REGULAR, false)?, FaceState::new(BOLD, true)?],
            pages: Vec::new(),
            page_images: Vec::new(),
            images: Vec::new(),
        })
    }

    /// Start a page; returns its index.
    pub fn add_page(&mut self) -> usize {
        self.pages.push(Content::new());
        self.page_images.push(Vec::new());
        self.pages.len() - 1
    }

    pub fn page_count(&self) -> usize {
        self.pages.len()
    }

    fn face(&self, face: Face) -> &FaceState {
        &self.faces[face as usize]
    }

    /// The width of `text` in points.
    pub fn width(&self, text: &str, size: f32, face: Face) -> f32 {
        self.face(face).width(text, size)
    }

    /// The cap height of the font at `size`, points.
    pub fn cap_height(&self, size: f32) -> f32 {
        self.faces[0].cap_height * size / 1000.0
    }

    /// `text` broken into lines no wider than `width` (at spaces; a word wider than the
    /// line stays whole).
    pub fn wrap(&self, text: &str, size: f32, face: Face, width: f32) -> Vec<String> {
        let mut lines = Vec::new();
        for paragraph in text.split('\n') {
            let mut line = String::new();
            for word in paragraph.split(' ') {
                let candidate = if line.is_empty() { word.to_string() } else { format!("{line} {word}") };
                if !line.is_empty() && self.width(&candidate, size, face) > width {
                    lines.push(std::mem::take(&mut line));
                    line = word.to_string();
                } else {
                    line = candidate;
                }
            }
            lines.push(line);
        }
        lines
    }

    /// Text with its baseline at `y` (from the top), `x` its start, end or middle.
    #[allow(clippy::too_many_arguments)]
    pub fn text(&mut self, page: usize, x: f32, y: f32, size: f32, face: Face, colour: Rgb, text: &str, align: Align) {
        if text.is_empty() {
            return;
        }
        let w = self.width(text, size, face);
        let x = match align {
            Align::Left => x,
            Align::Right => x - w,
            Align::Center => x - w / 2.0,
        };
        let bytes = self.faces[face as usize].encode(text);
        let c = &mut self.pages[page];
        c.set_fill_rgb(colour[0], colour[1], colour[2]);
        c.begin_text();
        c.set_font(face_name(face), size);
        c.next_line(x, PAGE_HEIGHT - y);
        c.show(Str(&bytes));
        c.end_text();
    }

    /// A straight line.
    pub fn line(&mut self, page: usize, from: [f32; 2], to: [f32; 2], width: f32, colour: Rgb) {
        let c = &mut self.pages[page];
        c.set_stroke_rgb(colour[0], colour[1], colour[2]);
        c.set_line_width(width);
        c.move_to(from[0], PAGE_HEIGHT - from[1]);
        c.line_to(to[0], PAGE_HEIGHT - to[1]);
        c.stroke();
    }

    /// A polyline through `points`.
    pub fn polyline(&mut self, page: usize, points: &[[f32; 2]], width: f32, colour: Rgb) {
        let Some(first) = points.first() else { return };
        let c = &mut self.pages[page];
        c.set_stroke_rgb(colour[0], colour[1], colour[2]);
        c.set_line_width(width);
        c.move_to(first[0], PAGE_HEIGHT - first[1]);
        for p in &points[1..] {
            c.line_to(p[0], PAGE_HEIGHT - p[1]);
        }
        c.stroke();
    }

    /// A rectangle with its top left corner at (x, y), filled and/or outlined.
    #[allow(clippy::too_many_arguments)]
    pub fn rect(&mut self, page: usize, x: f32, y: f32, w: f32, h: f32, fill: Option<Rgb>, stroke: Option<Rgb>) {
        let c = &mut self.pages[page];
        colours(c, fill, stroke);
        c.rect(x, PAGE_HEIGHT - y - h, w, h);
        paint(c, fill, stroke);
    }

    /// A circle, filled and/or outlined (four Bézier arcs).
    pub fn circle(&mut self, page: usize, centre: [f32; 2], r: f32, fill: Option<Rgb>, stroke: Option<Rgb>) {
        const K: f32 = 0.552_284_8; // 4/3 (√2 − 1)
        let (x, y) = (centre[0], PAGE_HEIGHT - centre[1]);
        let c = &mut self.pages[page];
        colours(c, fill, stroke);
        let k = K * r;
        c.move_to(x + r, y);
        c.cubic_to(x + r, y + k, x + k, y + r, x, y + r);
        c.cubic_to(x - k, y + r, x - r, y + k, x - r, y);
        c.cubic_to(x - r, y - k, x - k, y - r, x, y - r);
        c.cubic_to(x + k, y - r, x + r, y - k, x + r, y);
        c.close_path();
        paint(c, fill, stroke);
    }

    /// An image in the box with top left (x, y), `w` wide and `h` high.
    #[allow(clippy::too_many_arguments)]
    pub fn image(&mut self, page: usize, image: Image, x: f32, y: f32, w: f32, h: f32) {
        let index = self.images.len();
        self.images.push(image);
        self.page_images[page].push(index);
        let name = format!("Im{index}");
        let c = &mut self.pages[page];
        c.save_state();
        c.transform([w, 0.0, 0.0, h, x, PAGE_HEIGHT - y - h]);
        c.x_object(Name(name.as_bytes()));
        c.restore_state();
    }

    /// The finished PDF file.
    pub fn finish(self) -> Result<Vec<u8>, String> {
        let mut pdf = Pdf::new();
        let mut next = 1;
        let mut alloc = || {
            let r = Ref::new(next);
            next += 1;
            r
        };
        let catalog = alloc();
        let tree = alloc();
        let info = alloc();
        let font_ids: Vec<Ref> = (0..2).map(|_| alloc()).collect();
        let page_ids: Vec<Ref> = self.pages.iter().map(|_| alloc()).collect();
        let content_ids: Vec<Ref> = self.pages.iter().map(|_| alloc()).collect();
        let image_ids: Vec<(Ref, Ref)> = self.images.iter().map(|_| (alloc(), alloc())).collect();

        pdf.catalog(catalog).pages(tree);
        pdf.pages(tree).kids(page_ids.iter().copied()).count(page_ids.len() as i32);
        pdf.document_info(info)
            .title(TextStr(&self.title))
            .producer(TextStr(&format!("plumb {}", env!("CARGO_PKG_VERSION"))));

        for (i, (page_id, content_id)) in page_ids.iter().zip(&content_ids).enumerate() {
            let mut page = pdf.page(*page_id);
            page.media_box(Rect::new(0.0, 0.0, PAGE_WIDTH, PAGE_HEIGHT));
            page.parent(tree);
            page.contents(*content_id);
            let mut resources = page.resources();
            resources.fonts().pair(face_name(Face::Regular), font_ids[0]).pair(face_name(Face::Bold), font_ids[1]);
            if !self.page_images[i].is_empty() {
                let mut x = resources.x_objects();
                for &k in &self.page_images[i] {
                    let name = format!("Im{k}");
                    x.pair(Name(name.as_bytes()), image_ids[k].0);
                }
            }
        }
        for (content, id) in self.pages.into_iter().zip(&content_ids) {
            let bytes = zlib(&content.finish());
            pdf.stream(*id, &bytes).filter(Filter::FlateDecode);
        }
        for (image, (id, mask)) in self.images.iter().zip(&image_ids) {
            let rgb = zlib(&image.rgb);
            let mut x = pdf.image_xobject(*id, &rgb);
            deflated_8bit(&mut x, image.width, image.height);
            x.color_space().device_rgb();
            if image.alpha.is_some() {
                x.s_mask(*mask);
            }
            x.finish();
            if let Some(alpha) = &image.alpha {
                let a = zlib(alpha);
                let mut m = pdf.image_xobject(*mask, &a);
                deflated_8bit(&mut m, image.width, image.height);
                m.color_space().device_gray();
            }
        }
        for (face, font_id) in self.faces.iter().zip(font_ids) {
            write_font(&mut pdf, face, font_id, &mut alloc)?;
        }
        Ok(pdf.finish())
    }
}

/// A face as a Type 0 font with a CIDFontType2 descendant, its subset embedded, its
/// widths and a ToUnicode map.
fn write_font(pdf: &mut Pdf, face: &FaceState, id: Ref, alloc: &mut impl FnMut() -> Ref) -> Result<(), String> {
    let (cid, descriptor, file, cmap) = (alloc(), alloc(), alloc(), alloc());
    let base = if face.bold { "PLUMBB+DejaVuSans-Bold" } else { "PLUMBA+DejaVuSans" };
    let system = SystemInfo { registry: Str(b"Adobe"), ordering: Str(b"Identity"), supplement: 0 };
    pdf.type0_font(id)
        .base_font(Name(base.as_bytes()))
        .encoding_predefined(Name(b"Identity-H"))
        .descendant_font(cid)
        .to_unicode(cmap);
    let mut c = pdf.cid_font(cid);
    c.subtype(CidFontType::Type2);
    c.base_font(Name(base.as_bytes()));
    c.system_info(system);
    c.font_descriptor(descriptor);
    c.default_width(0.0);
    c.cid_to_gid_map_predefined(Name(b"Identity"));
    {
        let mut w = c.widths();
        for (gid, (_, advance)) in &face.used {
            w.consecutive(*gid, [*advance]);
        }
    }
    c.finish();
    let b = face.bbox;
    pdf.font_descriptor(descriptor)
        .name(Name(base.as_bytes()))
        .flags(FontFlags::NON_SYMBOLIC)
        .bbox(Rect::new(b[0], b[1], b[2], b[3]))
        .italic_angle(0.0)
        .ascent(face.ascent)
        .descent(face.descent)
        .cap_height(face.cap_height)
        .stem_v(if face.bold { 140.0 } else { 80.0 })
        .font_file2(file);
    let subset =
        subsetter::subset(face.data, 0, &face.remapper).map_err(|e| format!("the font cannot be subset: {e}"))?;
    pdf.stream(file, &zlib(&subset)).filter(Filter::FlateDecode);
    let mut map = UnicodeCmap::new(Name(b"Custom"), system);
    for (gid, (ch, _)) in &face.used {
        map.pair(*gid, *ch);
    }
    pdf.stream(cmap, &map.finish());
    Ok(())
}

/// An image's deflated 8-bit samples of `width` × `height` (its colour space set by the caller).
fn deflated_8bit(x: &mut pdf_writer::writers::ImageXObject, width: u32, height: u32) {
    x.filter(Filter::FlateDecode);
    x.width(width as i32);
    x.height(height as i32);
    x.bits_per_component(8);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widths_and_wrapping_follow_the_font() {
        let d = Document::new("t").unwrap();
        // DejaVu Sans's digits are all one width (tabular): "0000" and "1234" measure alike.
        assert!((d.width("0000", 10.0, Face::Regular) - d.width("1234", 10.0, Face::Regular)).abs() < 1e-4);
        assert!(d.width("W", 10.0, Face::Regular) > d.width("i", 10.0, Face::Regular));
        assert!(d.width("abc", 10.0, Face::Bold) > d.width("abc", 10.0, Face::Regular));
        let lines =
            d.wrap("one two three four five six", 10.0, Face::Regular, d.width("one two th", 10.0, Face::Regular));
        assert_eq!(lines, ["one two", "three four", "five six"]);
    }

    #[test]
    fn a_document_is_a_pdf_with_its_fonts_subset() {
        let mut d = Document::new("t").unwrap();
        let p = d.add_page();
        d.text(p, 50.0, 50.0, 12.0, Face::Bold, BLACK, "Calibration certificate", Align::Left);
        d.text(p, 50.0, 80.0, 9.0, Face::Regular, BLACK, "bx = −1.234 mg ± 0.05 µ°", Align::Left);
        d.circle(p, [100.0, 200.0], 30.0, None, Some(GREY));
        let bytes = d.finish().unwrap();
        assert!(bytes.starts_with(b"%PDF-"));
        // The two subsets are far smaller than the fonts (760 and 710 kB).
        assert!(bytes.len() < 60_000, "{} bytes", bytes.len());
    }
}
