//! The plain tokenizer: the delimiter, splitting a line into fields, and reading one
//! field as a number. The live line protocol and the slow path of the reader use it.

/// How a line splits into fields.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Delimiter {
    Char(u8),
    Whitespace,
}

impl Delimiter {
    /// The delimiter of a header or data line.
    pub fn detect(line: &[u8]) -> Delimiter {
        // `9,81;0,12;…` is semicolon-separated with decimal commas.
        if line.contains(&b';') {
            return Delimiter::Char(b';');
        }
        for d in [b',', b'\t'] {
            if line.contains(&d) {
                return Delimiter::Char(d);
            }
        }
        Delimiter::Whitespace
    }

    /// Whether a comma inside a field is a decimal comma.
    pub(super) fn decimal_comma(self) -> bool {
        self == Delimiter::Char(b';')
    }
}

pub(super) fn is_space(b: u8) -> bool {
    b == b' ' || b == b'\t' || b == b'\r'
}

/// Split a line into fields; calls `f(start, end)` with the byte range of each trimmed
/// field (the 1-based column of a field is `start + 1`).
pub fn split_fields(line: &[u8], delim: Delimiter, mut f: impl FnMut(usize, usize)) {
    match delim {
        Delimiter::Whitespace => {
            let mut i = 0;
            while i < line.len() {
                while i < line.len() && is_space(line[i]) {
                    i += 1;
                }
                let start = i;
                while i < line.len() && !is_space(line[i]) {
                    i += 1;
                }
                if i > start {
                    f(start, i);
                }
            }
        }
        Delimiter::Char(d) => {
            let mut start = 0;
            for field in line.split(|b| *b == d) {
                let mut a = 0;
                let mut b = field.len();
                while a < b && (is_space(field[a]) || field[a] == b'"') {
                    a += 1;
                }
                while b > a && (is_space(field[b - 1]) || field[b - 1] == b'"') {
                    b -= 1;
                }
                f(start + a, start + b);
                start += field.len() + 1;
            }
        }
    }
}

/// Parse a field as a finite number.
pub fn parse_number(field: &[u8]) -> Result<f64, &'static str> {
    let s = std::str::from_utf8(field).map_err(|_| "is not text")?;
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err("is not a finite number"),
        Err(_) => Err("is not a number"),
    }
}

/// [`parse_number`], reading one decimal comma as a decimal point when `decimal_comma`.
pub(super) fn parse_field(field: &[u8], decimal_comma: bool) -> Result<f64, &'static str> {
    if decimal_comma && field.contains(&b',') {
        let swapped: Vec<u8> = field.iter().map(|&b| if b == b',' { b'.' } else { b }).collect();
        return parse_number(&swapped);
    }
    parse_number(field)
}

pub(super) fn show(field: &[u8]) -> String {
    let s = String::from_utf8_lossy(&field[..field.len().min(40)]);
    s.chars().map(|c| if c.is_control() { '?' } else { c }).collect()
}
