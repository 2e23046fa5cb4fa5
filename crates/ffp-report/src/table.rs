//! Markdown tables and the number formats of the report.

/// A markdown table built row by row.
#[derive(Debug, Clone, Default)]
pub struct Table {
    header: Vec<String>,
    right: Vec<bool>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column titles; a title starting with `>` is right-aligned (numbers), and
    /// the `>` is not shown.
    #[must_use]
    pub fn new(header: &[&str]) -> Self {
        Self {
            header: header
                .iter()
                .map(|h| h.strip_prefix('>').unwrap_or(h).to_owned())
                .collect(),
            right: header.iter().map(|h| h.starts_with('>')).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row; missing cells are left empty, extra cells are dropped.
    pub fn row(&mut self, cells: Vec<String>) {
        let mut cells = cells;
        cells.resize(self.header.len(), String::new());
        self.rows.push(cells);
    }

    /// Number of rows.
    #[must_use]
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether no row was added.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The table in GitHub markdown, one line per row, ending with a newline. Pipes in cells are
    /// escaped so that they cannot break the layout.
    #[must_use]
    pub fn to_markdown(&self) -> String {
        let esc = |s: &str| s.replace('|', "\\|");
        let mut out = String::new();
        out += &format!(
            "| {} |\n",
            self.header
                .iter()
                .map(|h| esc(h))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        out += &format!(
            "|{}|\n",
            self.right
                .iter()
                .map(|&r| if r { "---:" } else { "---" })
                .collect::<Vec<_>>()
                .join("|")
        );
        for r in &self.rows {
            out += &format!(
                "| {} |\n",
                r.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | ")
            );
        }
        out
    }
}

/// A time in milliseconds with three significant digits (`0.0123`, `1.23`, `12.3`, `1234`).
#[must_use]
pub fn ms(x: f64) -> String {
    if !x.is_finite() {
        return "-".to_owned();
    }
    let a = x.abs();
    if a >= 1000.0 {
        format!("{x:.0}")
    } else if a >= 100.0 {
        format!("{x:.1}")
    } else if a >= 10.0 {
        format!("{x:.2}")
    } else if a >= 1.0 {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

/// An error or ratio in scientific notation with two significant digits (`1.2e-3`); `-` when
/// unknown, `0` for exactly zero, `inf`/`NaN` spelled out.
#[must_use]
pub fn sci(x: f64) -> String {
    if x == 0.0 {
        "0".to_owned()
    } else if x.is_nan() {
        "NaN".to_owned()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else {
        format!("{x:.1e}")
    }
}

/// A ratio such as a speed-up, with three significant digits and an `x`.
#[must_use]
pub fn ratio(x: f64) -> String {
    if !x.is_finite() {
        return "-".to_owned();
    }
    if x >= 100.0 {
        format!("{x:.0}x")
    } else if x >= 10.0 {
        format!("{x:.1}x")
    } else {
        format!("{x:.2}x")
    }
}

/// Bytes in binary units (`1.50 GiB`).
#[must_use]
pub fn bytes(b: u64) -> String {
    ffp_core::memory::human_bytes(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_layout() {
        let mut t = Table::new(&["method", ">ms"]);
        t.row(vec!["a|b".into(), ms(1.23456)]);
        t.row(vec!["c".into()]);
        assert_eq!(t.len(), 2);
        assert_eq!(
            t.to_markdown(),
            "| method | ms |\n|---|---:|\n| a\\|b | 1.235 |\n| c |  |\n"
        );
    }

    #[test]
    fn number_formats() {
        assert_eq!(ms(1234.4), "1234");
        assert_eq!(ms(123.44), "123.4");
        assert_eq!(ms(12.344), "12.34");
        assert_eq!(ms(0.01234), "1.23e-2");
        assert_eq!(ms(f64::NAN), "-");
        assert_eq!(sci(0.0012345), "1.2e-3");
        assert_eq!(sci(0.0), "0");
        assert_eq!(sci(f64::INFINITY), "inf");
        assert_eq!(sci(f64::NAN), "NaN");
        assert_eq!(ratio(123.4), "123x");
        assert_eq!(ratio(12.34), "12.3x");
        assert_eq!(ratio(1.234), "1.23x");
    }
}
