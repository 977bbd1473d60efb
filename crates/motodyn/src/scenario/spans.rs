//! Where each key of a scenario file is written: line and column of every dotted key
//! (`route.segment[1].start_m`), read from the spanned TOML tree, so that a problem found
//! anywhere in the checks can point at its line.

use std::collections::HashMap;
use toml::de::{DeTable, DeValue};

/// Line and column (both from 1; the column counts characters) of every key of a file.
#[derive(Debug, Default, Clone)]
pub struct Locations {
    at: HashMap<String, (usize, usize)>,
}

impl Locations {
    /// The locations of `text`'s keys (empty when the text is not valid TOML: the parse
    /// error carries its own line).
    pub fn of(text: &str) -> Self {
        let mut loc = Self::default();
        let Ok(doc) = DeTable::parse(text) else {
            return loc;
        };
        let lines = LineStarts::new(text);
        walk(doc.get_ref(), "", &lines, &mut loc.at);
        loc
    }

    /// The location of `key`, or of the nearest enclosing key that is written in the file
    /// (`torque_converter.speed_ratio[3]` → the line of `speed_ratio`).
    pub fn find(&self, key: &str) -> Option<(usize, usize)> {
        let mut k = key;
        loop {
            if let Some(&at) = self.at.get(k) {
                return Some(at);
            }
            let cut = k.rfind(['.', '['])?;
            k = &k[..cut];
        }
    }
}

/// Line and column (from 1, the column in characters) of byte `offset` in `text`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    LineStarts::new(text).position(offset.min(text.len()))
}

/// The line (from 1) and byte offset where the CSV record read at `position` starts in `text`
/// (the reader's position is where it began to read, before any blank lines it skipped).
pub fn csv_row_start(text: &str, position: Option<&csv::Position>) -> (usize, usize) {
    let (mut line, mut byte) = position.map_or((1, 0), |p| (p.line() as usize, p.byte() as usize));
    while let Some(c) = text
        .get(byte..)
        .and_then(|rest| rest.chars().next())
        .filter(|c| matches!(c, '\n' | '\r'))
    {
        line += usize::from(c == '\n');
        byte += 1;
    }
    (line, byte)
}

/// The column (from 1, in characters) where each cell of the CSV row at the start of `row`
/// begins (a comma inside quotes separates nothing).
pub fn csv_cell_columns(row: &str) -> Vec<usize> {
    let mut cols = vec![1];
    let mut quoted = false;
    for (n, c) in row.chars().enumerate() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => cols.push(n + 2),
            '\n' | '\r' if !quoted => break,
            _ => {}
        }
    }
    cols
}

/// The column (from 1, in characters) where cell `cell` of the CSV row starting at byte
/// `row_start` of `text` begins; 1 for a cell the row does not have.
pub fn csv_cell_column(text: &str, row_start: usize, cell: usize) -> usize {
    csv_cell_columns(text.get(row_start..).unwrap_or_default())
        .get(cell)
        .copied()
        .unwrap_or(1)
}

/// Line starts of a text, to turn byte offsets into (line, character column).
struct LineStarts<'t> {
    text: &'t str,
    starts: Vec<usize>,
}

impl<'t> LineStarts<'t> {
    fn new(text: &'t str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Self { text, starts }
    }

    fn position(&self, offset: usize) -> (usize, usize) {
        let line = self.starts.partition_point(|&s| s <= offset);
        let start = self.starts[line - 1];
        let col = self
            .text
            .get(start..offset)
            .map_or(1, |s| s.chars().count() + 1);
        (line, col)
    }
}

fn walk(
    table: &DeTable<'_>,
    prefix: &str,
    lines: &LineStarts<'_>,
    at: &mut HashMap<String, (usize, usize)>,
) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        at.entry(key.clone())
            .or_insert_with(|| lines.position(k.span().start));
        value(v.get_ref(), v.span().start, &key, lines, at);
    }
}

fn value(
    v: &DeValue<'_>,
    start: usize,
    key: &str,
    lines: &LineStarts<'_>,
    at: &mut HashMap<String, (usize, usize)>,
) {
    match v {
        DeValue::Table(t) => walk(t, key, lines, at),
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                let k = format!("{key}[{i}]");
                let s = item.span().start.max(start);
                at.entry(k.clone()).or_insert_with(|| lines.position(s));
                value(item.get_ref(), s, &k, lines, at);
            }
        }
        _ => {}
    }
}
