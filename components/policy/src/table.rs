//! Numeric CSV tables with a header (for `fluentpick gp fit` and the agreement tests). Parsing
//! only: the caller reads the file. Errors name the file, line and column.

use nalgebra::DMatrix;

/// A parse error pinned to a place in the file (1-based line and column numbers).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: {message}")]
pub struct TableError {
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub message: String,
}

/// A header and its numeric rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Parses `text` (named `file` in errors). Every value must be a finite number; every row
    /// must have as many fields as the header; at least one row.
    pub fn parse(file: &str, text: &str) -> Result<Self, TableError> {
        let err = |line: usize, column: usize, message: String| TableError {
            file: file.to_string(),
            line,
            column,
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((hl, header)) = lines.next() else {
            return Err(err(1, 1, "empty file: expected a header line".into()));
        };
        let columns: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
        if let Some(c) = columns.iter().position(|c| c.is_empty()) {
            return Err(err(hl + 1, c + 1, "empty column name in header".into()));
        }
        let mut rows = Vec::new();
        for (ln, line) in lines {
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != columns.len() {
                return Err(err(
                    ln + 1,
                    fields.len().min(columns.len()) + 1,
                    format!(
                        "row has {} fields but the header has {}",
                        fields.len(),
                        columns.len()
                    ),
                ));
            }
            let mut row = Vec::with_capacity(fields.len());
            for (c, f) in fields.iter().enumerate() {
                let v: f64 = f.trim().parse().map_err(|_| {
                    err(
                        ln + 1,
                        c + 1,
                        format!("column `{}`: `{}` is not a number", columns[c], f.trim()),
                    )
                })?;
                if !v.is_finite() {
                    return Err(err(
                        ln + 1,
                        c + 1,
                        format!("column `{}`: `{}` is not finite", columns[c], f.trim()),
                    ));
                }
                row.push(v);
            }
            rows.push(row);
        }
        if rows.is_empty() {
            return Err(err(hl + 2, 1, "no data rows after the header".into()));
        }
        Ok(Self { columns, rows })
    }

    /// Indices of columns whose names start with `prefix`.
    pub fn columns_with_prefix(&self, prefix: &str) -> Vec<usize> {
        self.columns
            .iter()
            .enumerate()
            .filter(|(_, c)| c.starts_with(prefix))
            .map(|(i, _)| i)
            .collect()
    }

    /// The chosen columns as an n × k matrix.
    pub fn matrix(&self, cols: &[usize]) -> DMatrix<f64> {
        DMatrix::from_fn(self.rows.len(), cols.len(), |i, j| self.rows[i][cols[j]])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_pins_errors() {
        let t = Table::parse("a.csv", "x0,x1,y0\n1,2,3\n4,5,6\n").unwrap();
        assert_eq!(t.columns_with_prefix("x"), vec![0, 1]);
        assert_eq!(t.matrix(&[2])[(1, 0)], 6.0);
        let e = Table::parse("a.csv", "x0,y0\n1,2\n3\n").unwrap_err();
        assert_eq!((e.line, e.column), (3, 2));
        assert!(e.to_string().starts_with("a.csv:3:2:"), "{e}");
        let e = Table::parse("a.csv", "x0,y0\n1,abc\n").unwrap_err();
        assert_eq!((e.line, e.column), (2, 2));
        let e = Table::parse("a.csv", "x0,y0\n1,NaN\n").unwrap_err();
        assert_eq!((e.line, e.column), (2, 2));
        assert!(e.message.contains("not finite"));
        let e = Table::parse("a.csv", "x0,y0\n").unwrap_err();
        assert!(e.message.contains("no data rows"));
        assert!(Table::parse("a.csv", "").is_err());
    }
}
