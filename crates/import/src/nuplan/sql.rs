//! SQLite access shared by the log and map readers: opening read-only,
//! checking tables, and reading loosely typed columns with errors that name
//! the file, the table, the row and the column.

use crate::ImportError;
use rusqlite::types::ValueRef;
use rusqlite::{Connection, OpenFlags, Row};
use std::path::Path;

/// An open SQLite file and its name for messages.
pub(crate) struct Db {
    pub conn: Connection,
    pub path: String,
}

impl Db {
    /// Opens `path` read-only; a file that is not SQLite fails here.
    pub fn open(path: &Path) -> Result<Db, ImportError> {
        let name = path.display().to_string();
        if let Err(source) = std::fs::metadata(path) {
            return Err(ImportError::io(&name, source));
        }
        let conn = Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(|e| syntax(&name, "file", e))?;
        // Touch the schema so "file is not a database" surfaces now.
        conn.query_row("SELECT count(*) FROM sqlite_master", [], |r| {
            r.get::<_, i64>(0)
        })
        .map_err(|e| syntax(&name, "file", e))?;
        Ok(Db { conn, path: name })
    }

    /// Whether a table (or view) of that name exists.
    pub fn has_table(&self, table: &str) -> Result<bool, ImportError> {
        self.conn
            .query_row(
                "SELECT count(*) FROM sqlite_master WHERE type IN ('table', 'view') AND name = ?1",
                [table],
                |r| r.get::<_, i64>(0),
            )
            .map(|n| n > 0)
            .map_err(|e| syntax(&self.path, "sqlite_master", e))
    }

    /// Fails naming the first table of `tables` that is missing.
    pub fn require(&self, tables: &[&str], what: &str) -> Result<(), ImportError> {
        for t in tables {
            if !self.has_table(t)? {
                return Err(ImportError::invalid(
                    &self.path,
                    format!("table {t}"),
                    format!("missing; {what} needs the tables {}", tables.join(", ")),
                ));
            }
        }
        Ok(())
    }

    /// The column names of a table.
    pub fn columns(&self, table: &str) -> Result<Vec<String>, ImportError> {
        let mut stmt = self
            .conn
            .prepare(&format!("PRAGMA table_info(\"{table}\")"))
            .map_err(|e| syntax(&self.path, format!("table {table}"), e))?;
        let names = stmt
            .query_map([], |r| r.get::<_, String>(1))
            .map_err(|e| syntax(&self.path, format!("table {table}"), e))?
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| syntax(&self.path, format!("table {table}"), e))?;
        Ok(names)
    }

    /// Fails naming the first of `cols` that `table` lacks.
    pub fn require_columns(&self, table: &str, cols: &[&str]) -> Result<(), ImportError> {
        let have = self.columns(table)?;
        for c in cols {
            if !have.iter().any(|h| h == c) {
                return Err(ImportError::invalid(
                    &self.path,
                    format!("table {table}"),
                    format!("missing column {c}"),
                ));
            }
        }
        Ok(())
    }

    /// Runs `sql` and maps every row with `f`; SQL errors name `table`.
    pub fn rows<T>(
        &self,
        table: &str,
        sql: &str,
        mut f: impl FnMut(&Row<'_>) -> Result<T, ImportError>,
    ) -> Result<Vec<T>, ImportError> {
        let at = format!("table {table}");
        let mut stmt = self
            .conn
            .prepare(sql)
            .map_err(|e| syntax(&self.path, &at, e))?;
        let mut rows = stmt.query([]).map_err(|e| syntax(&self.path, &at, e))?;
        let mut out = Vec::new();
        while let Some(row) = rows.next().map_err(|e| syntax(&self.path, &at, e))? {
            out.push(f(row)?);
        }
        Ok(out)
    }
}

/// A [`ImportError::Syntax`] from an SQLite error.
pub(crate) fn syntax(path: &str, at: impl Into<String>, e: rusqlite::Error) -> ImportError {
    ImportError::Syntax {
        path: path.to_string(),
        at: at.into(),
        reason: e.to_string(),
    }
}

/// Reads loosely typed columns of one row, naming the row in errors.
pub(crate) struct Cells<'a, 'r> {
    pub row: &'a Row<'r>,
    pub path: &'a str,
    /// `table lidar_box row 17`.
    pub at: String,
}

impl Cells<'_, '_> {
    fn value(&self, i: usize, col: &str) -> Result<ValueRef<'_>, ImportError> {
        self.row
            .get_ref(i)
            .map_err(|e| syntax(self.path, format!("{}, column {col}", self.at), e))
    }

    /// An [`ImportError::Invalid`] at this row and `col`.
    pub fn bad(&self, col: &str, reason: impl Into<String>) -> ImportError {
        ImportError::invalid(self.path, format!("{}, column {col}", self.at), reason)
    }

    /// A number; `None` for NULL.
    pub fn opt_f64(&self, i: usize, col: &str) -> Result<Option<f64>, ImportError> {
        match self.value(i, col)? {
            ValueRef::Null => Ok(None),
            ValueRef::Integer(v) => Ok(Some(v as f64)),
            ValueRef::Real(v) => Ok(Some(v)),
            ValueRef::Text(t) => std::str::from_utf8(t)
                .ok()
                .and_then(|s| s.trim().parse().ok())
                .map(Some)
                .ok_or_else(|| self.bad(col, "not a number")),
            ValueRef::Blob(_) => Err(self.bad(col, "a blob where a number is expected")),
        }
    }

    /// A finite number, required.
    pub fn f64(&self, i: usize, col: &str) -> Result<f64, ImportError> {
        match self.opt_f64(i, col)? {
            Some(v) if v.is_finite() => Ok(v),
            Some(v) => Err(self.bad(col, format!("must be finite, got {v}"))),
            None => Err(self.bad(col, "is NULL")),
        }
    }

    /// An integer (INTEGER, integral REAL or decimal TEXT); `None` for NULL.
    pub fn opt_i64(&self, i: usize, col: &str) -> Result<Option<i64>, ImportError> {
        match self.value(i, col)? {
            ValueRef::Null => Ok(None),
            ValueRef::Integer(v) => Ok(Some(v)),
            ValueRef::Real(v) if v.fract() == 0.0 && v.abs() < 9.0e15 => Ok(Some(v as i64)),
            ValueRef::Text(t) => {
                let s = std::str::from_utf8(t).unwrap_or("").trim();
                if s.is_empty() {
                    return Ok(None);
                }
                s.parse()
                    .map(Some)
                    .map_err(|_| self.bad(col, format!("`{s}` is not an integer")))
            }
            _ => Err(self.bad(col, "not an integer")),
        }
    }

    /// An integer, required.
    pub fn i64(&self, i: usize, col: &str) -> Result<i64, ImportError> {
        self.opt_i64(i, col)?
            .ok_or_else(|| self.bad(col, "is NULL"))
    }

    /// A token as lower-case hex: a BLOB (nuPlan's 8- or 16-byte tokens)
    /// or TEXT already in hex.
    pub fn token(&self, i: usize, col: &str) -> Result<String, ImportError> {
        match self.value(i, col)? {
            ValueRef::Blob(b) => Ok(b.iter().map(|x| format!("{x:02x}")).collect()),
            ValueRef::Text(t) => Ok(String::from_utf8_lossy(t).to_ascii_lowercase()),
            ValueRef::Null => Err(self.bad(col, "is NULL")),
            _ => Err(self.bad(col, "not a token (expected a BLOB)")),
        }
    }

    /// A blob, required.
    pub fn blob(&self, i: usize, col: &str) -> Result<Vec<u8>, ImportError> {
        match self.value(i, col)? {
            ValueRef::Blob(b) => Ok(b.to_vec()),
            ValueRef::Null => Err(self.bad(col, "is NULL")),
            _ => Err(self.bad(col, "not a geometry blob")),
        }
    }
}
