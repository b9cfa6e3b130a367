//! The concrete syntax of STL formulas (grammar and precedence in `docs/STL.md`).
//!
//! A hand-written lexer and recursive-descent parser. Nesting (parentheses and prefix
//! operators) and the depth of the resulting tree are both limited to [`MAX_DEPTH`], so
//! no input can exhaust the stack, here or in the recursive consumers of the tree.

use std::fmt;

use super::ast::{CmpOp, Formula, Span, SpanTree, TimeInterval};

/// Maximum nesting of parentheses and prefix operators, and maximum tree depth.
pub const MAX_DEPTH: usize = 256;

/// A syntax error, located in the source.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    /// 1-based line of the offending text.
    pub line: usize,
    /// 1-based column (in characters) of the offending text.
    pub column: usize,
    /// Byte offset of the offending text.
    pub offset: usize,
    /// What the parser expected there.
    pub expected: String,
    /// The offending text, or `end of input`.
    pub found: String,
    /// The source line and a caret line under the offending text.
    pub snippet: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let found = if self.found == END {
            END.to_string()
        } else {
            format!("`{}`", self.found)
        };
        write!(
            f,
            "line {}, column {}: expected {}, found {}\n{}",
            self.line, self.column, self.expected, found, self.snippet
        )
    }
}

impl std::error::Error for ParseError {}

const END: &str = "end of input";

impl std::str::FromStr for Formula {
    type Err = ParseError;

    fn from_str(src: &str) -> Result<Formula, ParseError> {
        parse(src)
    }
}

/// Parses a formula.
pub fn parse(src: &str) -> Result<Formula, ParseError> {
    parse_with_spans(src).map(|(f, _)| f)
}

/// Parses a formula and returns the source span of every subformula.
pub fn parse_with_spans(src: &str) -> Result<(Formula, SpanTree), ParseError> {
    let mut p = Parser {
        src,
        toks: lex(src),
        pos: 0,
        nesting: 0,
    };
    let node = p.implies_level()?;
    let t = p.peek();
    if t.kind != Tok::Eof {
        let what = match t.kind {
            Tok::RParen => "an operator or end of input (unbalanced `)`)",
            _ => "an operator (`and`, `or`, `implies`, `until`) or end of input",
        };
        return Err(p.error_at(p.pos, what));
    }
    Ok((node.f, node.spans))
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Tok {
    Ident,
    Number,
    Always,
    Eventually,
    Until,
    And,
    Or,
    Not,
    Implies,
    True,
    False,
    LParen,
    RParen,
    LBrack,
    RBrack,
    Comma,
    Colon,
    Cmp(CmpOp),
    Unknown,
    Eof,
}

#[derive(Clone, Copy, Debug)]
struct Token {
    kind: Tok,
    start: usize,
    end: usize,
}

fn keyword(word: &str) -> Option<Tok> {
    Some(match word {
        "always" | "G" => Tok::Always,
        "eventually" | "F" => Tok::Eventually,
        "until" | "U" => Tok::Until,
        "and" => Tok::And,
        "or" => Tok::Or,
        "not" => Tok::Not,
        "implies" => Tok::Implies,
        "true" => Tok::True,
        "false" => Tok::False,
        _ => return None,
    })
}

/// Words that cannot be variable names.
pub const KEYWORDS: &[&str] = &[
    "always",
    "G",
    "eventually",
    "F",
    "until",
    "U",
    "and",
    "or",
    "not",
    "implies",
    "true",
    "false",
];

/// Whether `name` can be written as a variable in the concrete syntax.
pub fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !KEYWORDS.contains(&name)
}

/// Length in bytes of a number literal at the start of `s` (optional sign, digits with an
/// optional fraction, optional exponent), or 0.
fn number_len(s: &[u8]) -> usize {
    let mut i = 0;
    if matches!(s.first(), Some(b'+' | b'-')) {
        i += 1;
    }
    let int_start = i;
    while s.get(i).is_some_and(u8::is_ascii_digit) {
        i += 1;
    }
    let mut digits = i > int_start;
    if s.get(i) == Some(&b'.') {
        let frac_start = i + 1;
        let mut j = frac_start;
        while s.get(j).is_some_and(u8::is_ascii_digit) {
            j += 1;
        }
        if digits || j > frac_start {
            digits = true;
            i = j;
        }
    }
    if !digits {
        return 0;
    }
    if matches!(s.get(i), Some(b'e' | b'E')) {
        let mut j = i + 1;
        if matches!(s.get(j), Some(b'+' | b'-')) {
            j += 1;
        }
        let exp_start = j;
        while s.get(j).is_some_and(u8::is_ascii_digit) {
            j += 1;
        }
        if j > exp_start {
            i = j;
        }
    }
    i
}

fn lex(src: &str) -> Vec<Token> {
    let b = src.as_bytes();
    let mut toks = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        let two = |x: u8, y: u8| c == x && b.get(i + 1) == Some(&y);
        let (kind, len) = if c.is_ascii_alphabetic() || c == b'_' {
            let mut j = i + 1;
            while j < b.len() && (b[j].is_ascii_alphanumeric() || b[j] == b'_') {
                j += 1;
            }
            (keyword(&src[i..j]).unwrap_or(Tok::Ident), j - i)
        } else if c.is_ascii_digit()
            || ((c == b'-' || c == b'+' || c == b'.') && number_len(&b[i..]) > 0)
        {
            (Tok::Number, number_len(&b[i..]))
        } else if two(b'-', b'>') {
            (Tok::Implies, 2)
        } else if two(b'&', b'&') {
            (Tok::And, 2)
        } else if two(b'|', b'|') {
            (Tok::Or, 2)
        } else if two(b'>', b'=') {
            (Tok::Cmp(CmpOp::Ge), 2)
        } else if two(b'<', b'=') {
            (Tok::Cmp(CmpOp::Le), 2)
        } else if two(b'=', b'=') {
            (Tok::Cmp(CmpOp::Eq), 2)
        } else if two(b'!', b'=') {
            // `!==` is RTAMT's spelling of `!=`.
            let len = if b.get(i + 2) == Some(&b'=') { 3 } else { 2 };
            (Tok::Cmp(CmpOp::Ne), len)
        } else {
            match c {
                b'&' => (Tok::And, 1),
                b'|' => (Tok::Or, 1),
                b'!' => (Tok::Not, 1),
                b'>' => (Tok::Cmp(CmpOp::Gt), 1),
                b'<' => (Tok::Cmp(CmpOp::Lt), 1),
                b'=' => (Tok::Cmp(CmpOp::Eq), 1),
                b'(' => (Tok::LParen, 1),
                b')' => (Tok::RParen, 1),
                b'[' => (Tok::LBrack, 1),
                b']' => (Tok::RBrack, 1),
                b',' => (Tok::Comma, 1),
                b':' => (Tok::Colon, 1),
                _ => {
                    // One whole (possibly multi-byte) character.
                    let len = src[i..].chars().next().map_or(1, char::len_utf8);
                    (Tok::Unknown, len)
                }
            }
        };
        i += len;
        toks.push(Token {
            kind,
            start,
            end: i,
        });
    }
    toks.push(Token {
        kind: Tok::Eof,
        start: src.len(),
        end: src.len(),
    });
    toks
}

/// A parsed subformula.
struct Node {
    f: Formula,
    spans: SpanTree,
    depth: usize,
    /// The span including this node's own parentheses, if any.
    outer: Span,
}

struct Parser<'a> {
    src: &'a str,
    toks: Vec<Token>,
    pos: usize,
    nesting: usize,
}

const FORMULA: &str =
    "a formula (a predicate such as `x >= 1`, `true`, `false`, `(`, `not`, `always`, `eventually`)";

impl Parser<'_> {
    fn peek(&self) -> Token {
        self.toks[self.pos]
    }

    fn bump(&mut self) -> Token {
        let t = self.toks[self.pos];
        if t.kind != Tok::Eof {
            self.pos += 1;
        }
        t
    }

    fn text(&self, t: Token) -> &str {
        &self.src[t.start..t.end]
    }

    fn error_at(&self, tok: usize, expected: &str) -> ParseError {
        let t = self.toks[tok];
        let found = if t.kind == Tok::Eof {
            END.to_string()
        } else {
            self.text(t).to_string()
        };
        error_at_span(self.src, t.start, t.end, expected, found)
    }

    fn enter(&mut self) -> Result<(), ParseError> {
        self.nesting += 1;
        if self.nesting > MAX_DEPTH {
            return Err(self.error_at(
                self.pos,
                &format!("at most {MAX_DEPTH} nested parentheses and prefix operators"),
            ));
        }
        Ok(())
    }

    fn leave(&mut self) {
        self.nesting -= 1;
    }

    /// Builds a node of depth `1 + max(children)`, rejecting trees deeper than
    /// [`MAX_DEPTH`] (blamed on the operator token `op`).
    fn make(
        &self,
        f: Formula,
        span: Span,
        children: Vec<(SpanTree, usize)>,
        op: usize,
    ) -> Result<Node, ParseError> {
        let depth = 1 + children.iter().map(|c| c.1).max().unwrap_or(0);
        if depth > MAX_DEPTH {
            return Err(self.error_at(op, &format!("a formula at most {MAX_DEPTH} operators deep")));
        }
        Ok(Node {
            f,
            spans: SpanTree {
                span,
                children: children.into_iter().map(|c| c.0).collect(),
            },
            depth,
            outer: span,
        })
    }

    fn binary(
        &self,
        l: Node,
        r: Node,
        op: usize,
        build: impl FnOnce(Box<Formula>, Box<Formula>) -> Formula,
    ) -> Result<Node, ParseError> {
        let span = Span {
            start: l.outer.start,
            end: r.outer.end,
        };
        let f = build(Box::new(l.f), Box::new(r.f));
        self.make(f, span, vec![(l.spans, l.depth), (r.spans, r.depth)], op)
    }

    // Precedence, loosest first, as in RTAMT 0.4.10 (checked by the precedence probes of
    // tests/rtamt.rs): implies < or < and < until < prefix operators.
    fn until_level(&mut self) -> Result<Node, ParseError> {
        let mut l = self.unary()?;
        while self.peek().kind == Tok::Until {
            let op = self.pos;
            self.bump();
            let iv = self.interval()?;
            let r = self.unary()?;
            l = self.binary(l, r, op, |a, b| Formula::Until(iv, a, b))?;
        }
        Ok(l)
    }

    fn implies_level(&mut self) -> Result<Node, ParseError> {
        let mut l = self.or_level()?;
        while self.peek().kind == Tok::Implies {
            let op = self.pos;
            self.bump();
            let r = self.or_level()?;
            l = self.binary(l, r, op, Formula::Implies)?;
        }
        Ok(l)
    }

    fn or_level(&mut self) -> Result<Node, ParseError> {
        let mut operands = vec![self.and_level()?];
        let mut ops = Vec::new();
        while self.peek().kind == Tok::Or {
            ops.push(self.pos);
            self.bump();
            operands.push(self.and_level()?);
        }
        self.balanced(operands, &ops, Formula::Or)
    }

    fn and_level(&mut self) -> Result<Node, ParseError> {
        let mut operands = vec![self.until_level()?];
        let mut ops = Vec::new();
        while self.peek().kind == Tok::And {
            ops.push(self.pos);
            self.bump();
            operands.push(self.until_level()?);
        }
        self.balanced(operands, &ops, Formula::And)
    }

    /// A chain `a ∘ b ∘ c ∘ …` of an associative operator (`and`, `or`: min and max)
    /// as a balanced tree, so its depth grows with the logarithm of its length: a
    /// scenario may list thousands of keep-out boxes, far more than [`MAX_DEPTH`].
    /// `ops[k]` is the token between operands `k` and `k + 1`. An odd count puts the
    /// extra operand on the left, so `a ∘ b ∘ c` keeps the grammar's `(a ∘ b) ∘ c`.
    fn balanced(
        &self,
        mut operands: Vec<Node>,
        ops: &[usize],
        build: fn(Box<Formula>, Box<Formula>) -> Formula,
    ) -> Result<Node, ParseError> {
        debug_assert_eq!(operands.len(), ops.len() + 1);
        if operands.len() == 1 {
            return Ok(operands.pop().expect("one operand"));
        }
        let k = operands.len().div_ceil(2);
        let right = operands.split_off(k);
        let l = self.balanced(operands, &ops[..k - 1], build)?;
        let r = self.balanced(right, &ops[k..], build)?;
        self.binary(l, r, ops[k - 1], build)
    }

    fn unary(&mut self) -> Result<Node, ParseError> {
        let t = self.peek();
        match t.kind {
            Tok::Not => {
                let op = self.pos;
                self.enter()?;
                self.bump();
                let a = self.unary()?;
                self.leave();
                let span = Span {
                    start: t.start,
                    end: a.outer.end,
                };
                let f = Formula::Not(Box::new(a.f));
                self.make(f, span, vec![(a.spans, a.depth)], op)
            }
            Tok::Always | Tok::Eventually => {
                let op = self.pos;
                self.enter()?;
                self.bump();
                let iv = self.interval()?;
                // Like RTAMT (checked against rtamt 0.4.10) and like `not`, a prefix
                // temporal operator binds tighter than every binary operator:
                // `F[0,1](A) & B` is `(F[0,1] A) & B`, so a conjunction of `G`/`F`
                // conjuncts needs no parentheses around each conjunct.
                let a = self.unary()?;
                self.leave();
                let span = Span {
                    start: t.start,
                    end: a.outer.end,
                };
                let body = Box::new(a.f);
                let f = if t.kind == Tok::Always {
                    Formula::Always(iv, body)
                } else {
                    Formula::Eventually(iv, body)
                };
                self.make(f, span, vec![(a.spans, a.depth)], op)
            }
            _ => self.primary(),
        }
    }

    fn primary(&mut self) -> Result<Node, ParseError> {
        let t = self.peek();
        let leaf = |f| Node {
            f,
            spans: SpanTree {
                span: Span {
                    start: t.start,
                    end: t.end,
                },
                children: vec![],
            },
            depth: 1,
            outer: Span {
                start: t.start,
                end: t.end,
            },
        };
        match t.kind {
            Tok::True => {
                self.bump();
                Ok(leaf(Formula::True))
            }
            Tok::False => {
                self.bump();
                Ok(leaf(Formula::False))
            }
            Tok::LParen => {
                self.enter()?;
                self.bump();
                let mut inner = self.implies_level()?;
                if self.peek().kind != Tok::RParen {
                    return Err(self.error_at(
                        self.pos,
                        "`)` or an operator (`and`, `or`, `implies`, `until`)",
                    ));
                }
                let close = self.bump();
                self.leave();
                inner.outer = Span {
                    start: t.start,
                    end: close.end,
                };
                Ok(inner)
            }
            Tok::Ident | Tok::Number => self.predicate(),
            _ => Err(self.error_at(self.pos, FORMULA)),
        }
    }

    fn constant(&self, tok: usize) -> Result<f64, ParseError> {
        let t = self.toks[tok];
        match self.text(t).parse::<f64>() {
            Ok(c) if c.is_finite() => Ok(c),
            _ => Err(self.error_at(tok, "a finite numeric constant")),
        }
    }

    fn predicate(&mut self) -> Result<Node, ParseError> {
        let first_pos = self.pos;
        let first = self.bump();
        let op_tok = self.peek();
        let Tok::Cmp(op) = op_tok.kind else {
            let what = if first.kind == Tok::Ident {
                format!(
                    "a comparison (`>=`, `>`, `<=`, `<`, `==`, `!=`) after variable `{}`",
                    self.text(first)
                )
            } else {
                "a comparison (`>=`, `>`, `<=`, `<`, `==`, `!=`) after the constant".to_string()
            };
            return Err(self.error_at(self.pos, &what));
        };
        self.bump();
        let second_pos = self.pos;
        let second = self.bump();
        let (var, op, c) = match (first.kind, second.kind) {
            (Tok::Ident, Tok::Number) => (self.text(first), op, self.constant(second_pos)?),
            (Tok::Number, Tok::Ident) => (self.text(second), op.flip(), self.constant(first_pos)?),
            (Tok::Ident, _) => {
                return Err(self.error_at(
                    second_pos,
                    "a numeric constant (predicates compare a variable with a constant)",
                ));
            }
            _ => {
                return Err(self.error_at(
                    second_pos,
                    "a variable name (predicates compare a variable with a constant)",
                ));
            }
        };
        let span = Span {
            start: first.start,
            end: second.end,
        };
        Ok(Node {
            f: Formula::Pred {
                var: var.to_string(),
                op,
                c,
            },
            spans: SpanTree {
                span,
                children: vec![],
            },
            depth: 1,
            outer: span,
        })
    }

    /// An optional `[a,b]` / `[a:b]` (`b` may be `inf`); absent means `[0, inf)`.
    fn interval(&mut self) -> Result<TimeInterval, ParseError> {
        if self.peek().kind != Tok::LBrack {
            return Ok(TimeInterval::unbounded());
        }
        self.bump();
        let lo_pos = self.pos;
        if self.peek().kind != Tok::Number {
            return Err(self.error_at(lo_pos, "a lower time bound (a number of seconds >= 0)"));
        }
        self.bump();
        let lo = self.constant(lo_pos)?;
        if lo < 0.0 {
            return Err(self.error_at(lo_pos, "a lower time bound >= 0"));
        }
        if !matches!(self.peek().kind, Tok::Comma | Tok::Colon) {
            return Err(self.error_at(self.pos, "`,` or `:` between the time bounds"));
        }
        self.bump();
        let hi_pos = self.pos;
        let hi_tok = self.bump();
        let hi = match hi_tok.kind {
            Tok::Number => {
                let hi = self.constant(hi_pos)?;
                if hi < lo {
                    return Err(self.error_at(
                        hi_pos,
                        &format!("an upper time bound >= the lower bound {lo}"),
                    ));
                }
                Some(hi)
            }
            Tok::Ident if self.text(hi_tok) == "inf" => None,
            _ => {
                return Err(self.error_at(
                    hi_pos,
                    "an upper time bound (a number of seconds, or `inf`)",
                ));
            }
        };
        if self.peek().kind != Tok::RBrack {
            return Err(self.error_at(self.pos, "`]` closing the interval"));
        }
        self.bump();
        Ok(TimeInterval { lo, hi })
    }
}

/// A [`ParseError`] at byte range `[start, end)` of `src`.
fn error_at_span(src: &str, start: usize, end: usize, expected: &str, found: String) -> ParseError {
    // An error at the end of input that trails whitespace (a formula ending in a newline) would
    // otherwise point at an empty last line: point just past the last token instead.
    let (start, end) = if start > 0 && src[start..].trim().is_empty() {
        let s = src.trim_end().len().min(start);
        (s, s)
    } else {
        (start, end)
    };
    let line_start = src[..start].rfind('\n').map_or(0, |k| k + 1);
    let line_end = src[start..].find('\n').map_or(src.len(), |k| start + k);
    let line = src[..start].matches('\n').count() + 1;
    let before = &src[line_start..start];
    let column = before.chars().count() + 1;
    // Keep tabs so that the caret lines up under tab-indented text.
    let pad: String = before
        .chars()
        .map(|c| if c == '\t' { '\t' } else { ' ' })
        .collect();
    let width = src[start..end.min(line_end).max(start)]
        .chars()
        .count()
        .max(1);
    let snippet = format!(
        "{}\n{}{}",
        &src[line_start..line_end],
        pad,
        "^".repeat(width)
    );
    ParseError {
        line,
        column,
        offset: start,
        expected: expected.to_string(),
        found,
        snippet,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Formula {
        parse(s).unwrap_or_else(|e| panic!("{s}: {e}"))
    }

    fn pred(var: &str, op: CmpOp, c: f64) -> Formula {
        Formula::Pred {
            var: var.into(),
            op,
            c,
        }
    }

    #[test]
    fn synonyms_and_flipped_predicates() {
        let x = pred("x", CmpOp::Ge, 0.5);
        assert_eq!(p("x >= 0.5"), x);
        assert_eq!(p("0.5 <= x"), x);
        assert_eq!(p("-2.5e-3 < y"), pred("y", CmpOp::Gt, -2.5e-3));
        assert_eq!(p("x!=1"), pred("x", CmpOp::Ne, 1.0));
        assert_eq!(p("x !== 1"), pred("x", CmpOp::Ne, 1.0));
        assert_eq!(p("x == 1E2"), pred("x", CmpOp::Eq, 100.0));
        assert_eq!(p("x>-3"), pred("x", CmpOp::Gt, -3.0));
        assert_eq!(p("x >= 5."), pred("x", CmpOp::Ge, 5.0));
        assert_eq!(p("x>=+.5"), pred("x", CmpOp::Ge, 0.5));
        assert_eq!(p("x = 2"), pred("x", CmpOp::Eq, 2.0));
        assert_eq!(p("x_1 < 1e+2"), pred("x_1", CmpOp::Lt, 100.0));
        assert_eq!(p(" G [ 0 , 5 ]\n\t( x>0 )"), p("G[0,5] x > 0"));
        assert_eq!(
            p("always[2,inf] x > 0"),
            Formula::Always(
                TimeInterval { lo: 2.0, hi: None },
                Box::new(pred("x", CmpOp::Gt, 0.0))
            )
        );
        assert_eq!(p("inf > 0"), pred("inf", CmpOp::Gt, 0.0));
        assert_eq!("x >= 0.5".parse::<Formula>(), Ok(x));
        for (a, b) in [
            ("always[0,5] x > 0", "G[0:5] x > 0"),
            ("eventually[1,2] x > 0", "F[1,2] x > 0"),
            ("x > 0 until[1,2] y > 0", "x > 0 U[1:2] y > 0"),
            ("always x > 0", "G[0,inf] x > 0"),
            ("x > 0 and y > 0", "x > 0 & y > 0"),
            ("x > 0 and y > 0", "x > 0 && y > 0"),
            ("x > 0 or y > 0", "x > 0 | y > 0"),
            ("x > 0 or y > 0", "x > 0 || y > 0"),
            ("not x > 0", "!x > 0"),
            ("x > 0 implies y > 0", "x > 0 -> y > 0"),
        ] {
            assert_eq!(p(a), p(b), "{a} vs {b}");
        }
        assert_eq!(
            p("always x > 0"),
            Formula::Always(
                TimeInterval::unbounded(),
                Box::new(pred("x", CmpOp::Gt, 0.0))
            )
        );
    }

    #[test]
    fn precedence() {
        // Prefix operators (not, always, eventually) > until > and > or > implies.
        assert_eq!(
            p("a > 0 or b > 0 and c > 0"),
            p("a > 0 or (b > 0 and c > 0)")
        );
        assert_eq!(p("not a > 0 and b > 0"), p("(not a > 0) and b > 0"));
        assert_eq!(
            p("a > 0 or b > 0 implies c > 0"),
            p("(a > 0 or b > 0) implies c > 0")
        );
        assert_eq!(p("a > 0 -> b > 0 -> c > 0"), p("(a > 0 -> b > 0) -> c > 0"));
        assert_eq!(p("G[0,1] a > 0 and b > 0"), p("(G[0,1] a > 0) and b > 0"));
        assert_eq!(
            p("a > 0 and F[0,1] b > 0 or c > 0"),
            p("(a > 0 and (F[0,1] b > 0)) or c > 0")
        );
        assert_eq!(
            p("F[0,1](a > 0) & G[0,2] !(b > 0 & c > 0)"),
            p("(F[0,1](a > 0)) & (G[0,2] (!(b > 0 & c > 0)))")
        );
        assert_eq!(
            p("G[0,1] not F x > 0 & y > 0"),
            p("(G[0,1] (not (F x > 0))) & y > 0")
        );
        assert_eq!(p("G[0,1] a > 0 U b > 0"), p("(G[0,1] a > 0) U b > 0"));
        assert_eq!(p("a > 0 U b > 0 U c > 0"), p("(a > 0 U b > 0) U c > 0"));
        assert_eq!(
            p("a > 0 and b > 0 U c > 0 or d > 0"),
            p("(a > 0 and (b > 0 U c > 0)) or d > 0")
        );
        assert_eq!(p("a > 0 U b > 0 -> c > 0"), p("(a > 0 U b > 0) -> c > 0"));
        assert_eq!(p("not G x > 0"), Formula::Not(Box::new(p("G x > 0"))));
    }

    #[test]
    fn spans_exclude_parentheses() {
        let src = "G[0,1] (x > 0 & y<1)";
        let (_, s) = parse_with_spans(src).unwrap();
        assert_eq!(&src[s.span.start..s.span.end], src);
        let body = &s.children[0];
        assert_eq!(&src[body.span.start..body.span.end], "x > 0 & y<1");
        assert_eq!(
            &src[body.children[1].span.start..body.children[1].span.end],
            "y<1"
        );
    }

    #[test]
    fn error_messages_locate_the_problem() {
        let e = parse("G[0,5] (x > 0 &\n  y >= )").unwrap_err();
        assert_eq!((e.line, e.column, e.offset), (2, 8, 23));
        assert_eq!(e.found, ")");
        assert_eq!(
            e.to_string(),
            "line 2, column 8: expected a numeric constant (predicates compare a variable \
             with a constant), found `)`\n  y >= )\n       ^"
        );
        let e = parse("x > 0 and").unwrap_err();
        assert_eq!((e.line, e.column), (1, 10));
        assert_eq!(e.found, "end of input");
        assert!(e.to_string().contains("found end of input"));
        let e = parse("G[5,2] x > 0").unwrap_err();
        assert_eq!((e.column, e.found.as_str()), (5, "2"));
        assert!(e.expected.contains(">= the lower bound 5"));
        let e = parse("G[-1,2] x > 0").unwrap_err();
        assert_eq!(e.column, 3);
        let e = parse("x > 1e400").unwrap_err();
        assert_eq!(e.expected, "a finite numeric constant");
        assert_eq!(e.found, "1e400");
        let e = parse("x > 0 $ y").unwrap_err();
        assert_eq!((e.column, e.found.as_str()), (7, "$"));
        let e = parse("(x > 0").unwrap_err();
        assert!(e.expected.starts_with("`)`"));
        let e = parse("x > 0)").unwrap_err();
        assert!(e.expected.contains("unbalanced"));
        let e = parse("x > y").unwrap_err();
        assert_eq!(e.found, "y");
        let e = parse("1 > 2").unwrap_err();
        assert!(e.expected.starts_with("a variable name"));
        let e = parse("always > 2").unwrap_err();
        assert!(e.expected.starts_with("a formula"));
        let e = parse("\tx >").unwrap_err();
        assert_eq!(e.snippet, "\tx >\n\t   ^");
        let e = parse("é > 1").unwrap_err();
        assert_eq!((e.column, e.found.as_str()), (1, "é"));
    }

    #[test]
    fn error_at_end_of_multi_line_input_points_past_the_last_token() {
        let e = parse("G[0,5] (x > 1 &\n  y <\n").unwrap_err();
        assert_eq!((e.line, e.column), (2, 6));
        assert_eq!(e.snippet, "  y <\n     ^");
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let deep = format!("{}x > 0{}", "(".repeat(100_000), ")".repeat(100_000));
        let e = parse(&deep).unwrap_err();
        assert!(e.expected.contains("256"), "{e}");
        let deep = format!("{}x > 0", "!".repeat(100_000));
        assert!(parse(&deep).unwrap_err().expected.contains("256"));
        // A non-associative chain stays left-nested, so its length is its depth.
        let long = vec!["x > 0"; 100_000].join(" U[0,1] ");
        assert!(parse(&long).unwrap_err().expected.contains("256"));
        let long = vec!["x > 0"; 100_000].join(" -> ");
        assert!(parse(&long).unwrap_err().expected.contains("256"));
        let ok = format!("{}x > 0{}", "(".repeat(200), ")".repeat(200));
        assert!(parse(&ok).is_ok());
    }

    #[test]
    fn long_and_or_chains_are_balanced_and_mean_the_same() {
        // 100 000 keep-out boxes: depth ~log2, not 100 000.
        let long = vec!["x > 0"; 100_000].join(" & ");
        assert!(parse(&long).unwrap().depth() <= 20);
        let long = vec!["y < 1"; 100_000].join(" | ");
        assert!(parse(&long).unwrap().depth() <= 20);
        // Short chains keep the grammar's left-nested shape.
        assert_eq!(
            parse("x > 0 & x > 1 & x > 2").unwrap(),
            parse("(x > 0 & x > 1) & x > 2").unwrap()
        );
        // The balanced tree means the same: robustness is the min (max) over the atoms,
        // compared with a hand-built left-nested chain, sample by sample.
        let xs: Vec<f64> = (0..40).map(|k| ((k * 37) % 23) as f64 - 11.0).collect();
        let trace = crate::stl::Trace::new(0.1, vec![("x".into(), xs)]).unwrap();
        for (sep, build) in [
            (" & ", Formula::And as fn(_, _) -> _),
            (" | ", Formula::Or as fn(_, _) -> _),
        ] {
            let atoms: Vec<String> = (0..300).map(|k| format!("x > {}", k % 17 - 8)).collect();
            let chain = parse(&atoms.join(sep)).unwrap();
            let nested = atoms
                .iter()
                .map(|a| parse(a).unwrap())
                .reduce(|l, r| build(Box::new(l), Box::new(r)))
                .unwrap();
            assert_ne!(chain, nested, "balanced, not left-nested");
            assert_eq!(
                crate::stl::robustness(&chain, &trace).unwrap(),
                crate::stl::robustness(&nested, &trace).unwrap()
            );
        }
    }
}
