//! Fixed-point decimal printing, the hot loop of the text formats (a 5-minute dance is
//! 1–2 million numbers). The same digits as `format!("{v:.N}")`: values whose scaled
//! fraction is too near one half to round safely in floating point go through `format!`.

/// A growing text buffer written in place: the digits of a number are stored straight
/// into it, back to front, without a copy per number (the copies dominated).
pub struct Text {
    buf: Vec<u8>,
    len: usize,
}

impl From<Vec<u8>> for Text {
    fn from(buf: Vec<u8>) -> Text {
        let len = buf.len();
        Text { buf, len }
    }
}

impl Text {
    fn room(&mut self, n: usize) {
        if self.len + n > self.buf.len() {
            let size = (self.buf.len() * 2).max(self.len + n).max(64);
            self.buf.resize(size, 0);
        }
    }

    /// Room for `extra` more bytes at once: a writer that knows its size spares the
    /// buffer's repeated doubling (each a copy, and fresh pages faulted in).
    pub fn reserve(&mut self, extra: usize) {
        if self.len + extra > self.buf.len() {
            self.buf.resize(self.len + extra, 0);
        }
    }

    pub fn byte(&mut self, b: u8) {
        self.room(1);
        self.buf[self.len] = b;
        self.len += 1;
    }

    pub fn bytes(&mut self, s: &[u8]) {
        self.room(s.len());
        self.buf[self.len..self.len + s.len()].copy_from_slice(s);
        self.len += s.len();
    }

    /// Appends `v` with `D` fractional digits (at most 9). With `trim`, trailing zeros
    /// and a bare point are dropped (`1.250000` → `1.25`, `2.000` → `2`). Zero never
    /// gets a minus sign.
    /// `D` is a constant so that the divisions by 10^D compile to multiplications.
    pub fn fixed<const D: u32>(&mut self, v: f64, trim: bool) {
        let decimals = D;
        let pow = const { POW10[D as usize] };
        let scaled = v.abs() * pow as f64;
        // The fast path needs an exact integer part and a fraction far enough from one
        // half that the product's own rounding cannot decide (below 2^32 an ulp is under
        // 1e-6). Casts, not `round`/`trunc`, which are library calls on baseline x86-64.
        if scaled.is_nan() || scaled >= 4.294_967_296e9 {
            self.bytes(std_digits(v, decimals, trim).as_bytes());
            return;
        }
        // Signed conversions are single instructions; the value is below 2^32.
        let t = scaled as i64;
        let rest = scaled - t as f64;
        if (rest - 0.5).abs() < 1e-6 {
            self.bytes(std_digits(v, decimals, trim).as_bytes());
            return;
        }
        let units = t as u64 + u64::from(rest > 0.5);
        let (mut whole, mut frac) = (units / pow, units % pow);
        let mut digits = decimals as usize;
        if trim {
            while digits > 0 && frac % 10 == 0 {
                frac /= 10;
                digits -= 1;
            }
        }
        let whole_digits = if whole < 10 {
            1
        } else {
            POW10[1..].iter().take_while(|&&p| whole >= p).count() + 1
        };
        let negative = units != 0 && v.is_sign_negative();
        let point = usize::from(digits > 0);
        let total = usize::from(negative) + whole_digits + point + digits;
        self.room(total);
        let dst = &mut self.buf[self.len..self.len + total];
        let mut i = total;
        while digits >= 2 {
            let pair = (frac % 100) as usize * 2;
            dst[i - 2..i].copy_from_slice(&PAIRS[pair..pair + 2]);
            frac /= 100;
            digits -= 2;
            i -= 2;
        }
        if digits == 1 {
            i -= 1;
            dst[i] = b'0' + frac as u8;
        }
        if point == 1 {
            i -= 1;
            dst[i] = b'.';
        }
        for _ in 0..whole_digits {
            i -= 1;
            dst[i] = b'0' + (whole % 10) as u8;
            whole /= 10;
        }
        if negative {
            dst[0] = b'-';
        }
        self.len += total;
    }

    /// `[v0,v1,...]`, each with `decimals` digits, trailing zeros trimmed.
    pub fn array<const D: u32>(&mut self, values: &[f64]) {
        self.byte(b'[');
        for (i, v) in values.iter().enumerate() {
            if i > 0 {
                self.byte(b',');
            }
            self.fixed::<D>(*v, true);
        }
        self.byte(b']');
    }

    pub fn into_vec(mut self) -> Vec<u8> {
        self.buf.truncate(self.len);
        // Give back what the size estimate over-reserved.
        self.buf.shrink_to_fit();
        self.buf
    }
}

/// "00" to "99".
const PAIRS: &[u8; 200] = b"0001020304050607080910111213141516171819\
2021222324252627282930313233343536373839\
4041424344454647484950515253545556575859\
6061626364656667686970717273747576777879\
8081828384858687888990919293949596979899";

const POW10: [u64; 10] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
];

/// The standard formatter's digits, for the values the fast path cannot round surely.
#[cold]
fn std_digits(v: f64, decimals: u32, trim: bool) -> String {
    let mut text = format!("{v:.prec$}", prec = decimals as usize);
    if text.starts_with('-') && text[1..].bytes().all(|b| b == b'0' || b == b'.') {
        text.remove(0);
    }
    if trim {
        trim_zeros(&mut text);
    }
    text
}

/// Serialises `head` (a JSON object) and appends `"key":` and whatever `tail` writes as
/// its last member: the big numeric arrays go through [`Text`], the rest through
/// serde.
pub fn object_with_tail(
    head: &impl serde::Serialize,
    key: &str,
    tail: impl FnOnce(&mut Text),
) -> Vec<u8> {
    let mut out = serde_json::to_vec(head).expect("the document serialises");
    debug_assert_eq!(out.last(), Some(&b'}'));
    out.pop();
    if out.len() > 1 {
        out.push(b',');
    }
    out.extend_from_slice(serde_json::to_string(key).expect("a key").as_bytes());
    out.push(b':');
    let mut text = Text::from(out);
    tail(&mut text);
    text.byte(b'}');
    text.into_vec()
}

fn trim_zeros(text: &mut String) {
    if text.contains('.') {
        while text.ends_with('0') {
            text.pop();
        }
        if text.ends_with('.') {
            text.pop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixed(v: f64, d: u32, trim: bool) -> String {
        let mut t = Text::from(Vec::new());
        match d {
            2 => t.fixed::<2>(v, trim),
            4 => t.fixed::<4>(v, trim),
            6 => t.fixed::<6>(v, trim),
            _ => unreachable!(),
        }
        String::from_utf8(t.into_vec()).unwrap()
    }

    #[test]
    fn same_digits_as_the_standard_formatter() {
        // A deterministic spread of magnitudes and signs, plus the awkward cases.
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut values = vec![
            0.0,
            -0.0,
            1e-7,
            -4e-7,
            0.5,
            2.5,
            -2.5,
            0.0000005,
            0.0000015,
            123.4567895,
            1e15,
            -3.0e17,
            179.999_999_5,
        ];
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let mantissa = (x >> 11) as f64 / (1u64 << 53) as f64;
            let exponent = ((x & 0xF) as i32) - 6;
            let sign = if x & 0x10 == 0 { 1.0 } else { -1.0 };
            values.push(sign * mantissa * 10f64.powi(exponent));
        }
        for v in values {
            for (d, trim) in [(6, false), (6, true), (4, true), (2, false)] {
                assert_eq!(fixed(v, d, trim), std_digits(v, d, trim), "{v:e} at {d}");
            }
        }
        assert_eq!(fixed(-0.0000001, 6, false), "0.000000");
        assert_eq!(fixed(1.25, 6, true), "1.25");
        assert_eq!(fixed(-2.0, 4, true), "-2");
    }

    #[test]
    fn documents_get_their_tail_and_stay_json() {
        let doc = object_with_tail(&serde_json::json!({"a": 1}), "frames", |out| {
            out.array::<4>(&[1.5, -0.0, 2.123456789])
        });
        let v: serde_json::Value = serde_json::from_slice(&doc).unwrap();
        assert_eq!(v, serde_json::json!({"a": 1, "frames": [1.5, 0, 2.1235]}));
        let empty = object_with_tail(&serde_json::json!({}), "x", |out| out.byte(b'0'));
        assert_eq!(empty, b"{\"x\":0}");
    }
}
