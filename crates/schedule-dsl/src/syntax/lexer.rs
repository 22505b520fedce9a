//! Tokens of the text syntax. Units are lexed only right after a number,
//! so `m` and `s` stay usable as identifiers elsewhere.

use crate::ast::Unit;
use crate::diagnostic::{Code, Diagnostic, Span};

/// A token kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Tok {
    /// An identifier or keyword.
    Ident(String),
    /// A number, with its source text.
    Num(f64, String),
    /// A string literal, unescaped.
    Str(String),
    /// A unit following a number.
    Unit(Unit),
    /// `(`
    LParen,
    /// `)`
    RParen,
    /// `{`
    LBrace,
    /// `}`
    RBrace,
    /// `[`
    LBracket,
    /// `]`
    RBracket,
    /// `,`
    Comma,
    /// `=`
    Eq,
    /// `->`
    Arrow,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// End of input.
    Eof,
}

impl Tok {
    /// How the token reads in messages.
    pub fn describe(&self) -> String {
        match self {
            Tok::Ident(s) => format!("`{s}`"),
            Tok::Num(_, t) => format!("number `{t}`"),
            Tok::Str(_) => "a string".to_string(),
            Tok::Unit(u) => format!("unit `{}`", u.symbol()),
            Tok::LParen => "`(`".into(),
            Tok::RParen => "`)`".into(),
            Tok::LBrace => "`{`".into(),
            Tok::RBrace => "`}`".into(),
            Tok::LBracket => "`[`".into(),
            Tok::RBracket => "`]`".into(),
            Tok::Comma => "`,`".into(),
            Tok::Eq => "`=`".into(),
            Tok::Arrow => "`->`".into(),
            Tok::Lt => "`<`".into(),
            Tok::Le => "`<=`".into(),
            Tok::Gt => "`>`".into(),
            Tok::Ge => "`>=`".into(),
            Tok::Eof => "end of input".into(),
        }
    }
}

/// A token with its span.
#[derive(Debug, Clone, PartialEq)]
pub struct Token {
    /// The kind.
    pub tok: Tok,
    /// Where it is.
    pub span: Span,
}

fn is_ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

const UNITS: [(&str, Unit); 6] = [
    ("m/s^2", Unit::MPerS2),
    ("m/s²", Unit::MPerS2),
    ("m/s2", Unit::MPerS2),
    ("m/s", Unit::MPerS),
    ("m", Unit::M),
    ("s", Unit::S),
];

fn error(start: usize, end: usize, message: String, help: &str) -> Diagnostic {
    let mut d = Diagnostic::new(Code::Syntax, "", message, help);
    d.span = Some(Span::new(start, end));
    d
}

/// Splits `src` into tokens, ending with [`Tok::Eof`].
pub fn lex(src: &str) -> Result<Vec<Token>, Diagnostic> {
    let mut out: Vec<Token> = Vec::new();
    let bytes = src.as_bytes();
    let mut i = 0;
    while i < src.len() {
        let c = src[i..].chars().next().unwrap_or(' ');
        let start = i;
        if c.is_whitespace() {
            i += c.len_utf8();
            continue;
        }
        if c == '#' {
            while i < src.len() && bytes[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        let after_number = matches!(
            out.last(),
            Some(Token {
                tok: Tok::Num(..),
                ..
            })
        );
        if after_number
            && let Some((text, unit)) = UNITS.iter().find(|(text, _)| {
                src[i..].starts_with(text)
                    && !src[i + text.len()..]
                        .chars()
                        .next()
                        .is_some_and(is_ident_char)
            })
        {
            i += text.len();
            out.push(Token {
                tok: Tok::Unit(*unit),
                span: Span::new(start, i),
            });
            continue;
        }
        let simple = match c {
            '(' => Some(Tok::LParen),
            ')' => Some(Tok::RParen),
            '{' => Some(Tok::LBrace),
            '}' => Some(Tok::RBrace),
            '[' => Some(Tok::LBracket),
            ']' => Some(Tok::RBracket),
            ',' => Some(Tok::Comma),
            '=' => Some(Tok::Eq),
            _ => None,
        };
        if let Some(tok) = simple {
            i += 1;
            out.push(Token {
                tok,
                span: Span::new(start, i),
            });
            continue;
        }
        if c == '<' || c == '>' {
            let eq = src[i + 1..].starts_with('=');
            let tok = match (c, eq) {
                ('<', false) => Tok::Lt,
                ('<', true) => Tok::Le,
                ('>', false) => Tok::Gt,
                _ => Tok::Ge,
            };
            i += if eq { 2 } else { 1 };
            out.push(Token {
                tok,
                span: Span::new(start, i),
            });
            continue;
        }
        if c == '-' && src[i + 1..].starts_with('>') {
            i += 2;
            out.push(Token {
                tok: Tok::Arrow,
                span: Span::new(start, i),
            });
            continue;
        }
        if c.is_ascii_digit()
            || (c == '-' && src[i + 1..].starts_with(|d: char| d.is_ascii_digit()))
        {
            i = lex_number(src, i);
            let text = &src[start..i];
            let value: f64 = text.parse().map_err(|_| {
                error(
                    start,
                    i,
                    format!("`{text}` is not a number"),
                    "write numbers like 12, 0.5 or -3.25",
                )
            })?;
            if !value.is_finite() {
                return Err(error(
                    start,
                    i,
                    format!("`{text}` is too large"),
                    "numbers must be finite",
                ));
            }
            out.push(Token {
                tok: Tok::Num(value, text.to_string()),
                span: Span::new(start, i),
            });
            continue;
        }
        if c.is_ascii_alphabetic() || c == '_' {
            while i < src.len() && is_ident_char(bytes[i] as char) {
                i += 1;
            }
            out.push(Token {
                tok: Tok::Ident(src[start..i].to_string()),
                span: Span::new(start, i),
            });
            continue;
        }
        if c == '"' {
            let (s, end) = lex_string(src, i)?;
            i = end;
            out.push(Token {
                tok: Tok::Str(s),
                span: Span::new(start, i),
            });
            continue;
        }
        return Err(error(
            start,
            start + c.len_utf8(),
            format!("unexpected character `{}`", c.escape_default()),
            "see the DSL reference in the crate documentation",
        ));
    }
    out.push(Token {
        tok: Tok::Eof,
        span: Span::new(src.len(), src.len()),
    });
    Ok(out)
}

fn lex_number(src: &str, mut i: usize) -> usize {
    let b = src.as_bytes();
    let digits = |mut i: usize| {
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    if b[i] == b'-' {
        i += 1;
    }
    i = digits(i);
    if i + 1 < b.len() && b[i] == b'.' && b[i + 1].is_ascii_digit() {
        i = digits(i + 1);
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        if j < b.len() && b[j].is_ascii_digit() {
            i = digits(j);
        }
    }
    i
}

fn lex_string(src: &str, start: usize) -> Result<(String, usize), Diagnostic> {
    let mut out = String::new();
    let mut chars = src[start + 1..].char_indices();
    while let Some((k, c)) = chars.next() {
        let at = start + 1 + k;
        match c {
            '"' => return Ok((out, at + 1)),
            '\\' => {
                let Some((_, e)) = chars.next() else { break };
                match e {
                    'n' => out.push('\n'),
                    't' => out.push('\t'),
                    'r' => out.push('\r'),
                    '0' => out.push('\0'),
                    '"' => out.push('"'),
                    '\\' => out.push('\\'),
                    'u' => {
                        let rest = &src[at + 2..];
                        let close = rest.find('}');
                        let code = match (rest.starts_with('{'), close) {
                            (true, Some(close)) => u32::from_str_radix(&rest[1..close], 16)
                                .ok()
                                .and_then(char::from_u32)
                                .map(|ch| (ch, close)),
                            _ => None,
                        };
                        let Some((ch, close)) = code else {
                            return Err(error(
                                at,
                                at + 2,
                                "bad unicode escape".into(),
                                "write `\\u{hex}`",
                            ));
                        };
                        out.push(ch);
                        for _ in 0..=close {
                            chars.next();
                        }
                    }
                    other => {
                        return Err(error(
                            at,
                            at + 1 + other.len_utf8(),
                            format!("unknown escape `\\{}`", other.escape_default()),
                            "escapes are \\n \\t \\r \\0 \\\" \\\\ and \\u{hex}",
                        ));
                    }
                }
            }
            c => out.push(c),
        }
    }
    Err(error(
        start,
        src.len(),
        "unterminated string".into(),
        "close the string with `\"`",
    ))
}
