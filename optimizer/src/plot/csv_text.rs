//! Every CSV quadcpg writes, through the `csv` crate: one quoting rule (RFC 4180: a field holding a
//! comma, a quote or a line break is quoted and its quotes doubled), where hand-written writers
//! once quoted two ways. Numbers are formatted by the caller, so that their text is exactly the
//! shortest round trip (`{}`) or the precision the file promises.

/// A CSV being written into memory: a header, then rows.
pub struct Csv {
    w: ::csv::Writer<Vec<u8>>,
}

impl Csv {
    /// A CSV whose first row is `header`.
    pub fn new<I, T>(header: I) -> Self
    where
        I: IntoIterator<Item = T>,
        T: AsRef<[u8]>,
    {
        let mut c = Self::rows_only();
        c.row(header);
        c
    }

    /// A CSV of rows only, with no header: rows appended to a file that already has one.
    pub fn rows_only() -> Self {
        Self {
            w: ::csv::WriterBuilder::new()
                .has_headers(false)
                .flexible(true)
                .terminator(::csv::Terminator::Any(b'\n'))
                .from_writer(Vec::new()),
        }
    }

    /// Appends one row of fields.
    pub fn row<I, T>(&mut self, fields: I)
    where
        I: IntoIterator<Item = T>,
        T: AsRef<[u8]>,
    {
        // Writing into a Vec cannot fail.
        self.w
            .write_record(fields)
            .expect("a CSV row is written into memory");
    }

    /// The text written so far.
    pub fn text(self) -> String {
        let bytes = self
            .w
            .into_inner()
            .expect("a CSV in memory flushes without error");
        String::from_utf8(bytes).expect("every field is UTF-8 text")
    }
}

/// `{}` of each of `values`: a row's numbers as their shortest round-trip text.
pub fn fields<T: std::fmt::Display>(values: &[T]) -> Vec<String> {
    values.iter().map(|v| v.to_string()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_field_with_a_comma_a_quote_or_a_line_break_is_quoted_and_its_quotes_doubled() {
        let mut c = Csv::new(["table", "value"]);
        c.row(["plain", "1"]);
        c.row(["a, \"b\"", "2"]);
        c.row(["two\nlines", ""]);
        assert_eq!(
            c.text(),
            "table,value\nplain,1\n\"a, \"\"b\"\"\",2\n\"two\nlines\",\n"
        );
    }

    #[test]
    fn rows_only_has_no_header_and_rows_may_differ_in_length() {
        let mut c = Csv::rows_only();
        c.row(fields(&[1.5, 2.0]));
        c.row(fields(&[3]));
        assert_eq!(c.text(), "1.5,2\n3\n");
    }
}
