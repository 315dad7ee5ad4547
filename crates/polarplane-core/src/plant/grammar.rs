//! The `.lsys` text format: a parser for bracketed, parametric, stochastic
//! L-systems (Prusinkiewicz & Lindenmayer, "The Algorithmic Beauty of Plants",
//! 1990, chapters 1.10 and 5: "ABOP" below).
//!
//! The format is documented for users in `docs/lsystem.md`. In short:
//!
//! ```text
//! # a comment runs to the end of the line
//! depth: 5                      # derivation steps
//! angle: 30                     # default turning angle [deg]
//! define R = 0.7                # a named constant (may use earlier ones)
//! axiom: !(0.1) A(1)
//! A(l) : l > 0.2                # predecessor(parameters) : condition
//!     -> (0.6) F(l) [+A(l*R)] [-A(l*R)]    # -> (probability) successor
//!     -> (0.4) F(l) A(l*R)
//! ignore: + - F                 # skipped when matching contexts
//! B(x) < A(l) > C -> A(l + x)   # left and right contexts (ABOP §1.8)
//! ```
//!
//! Module names are single characters: a letter or one of the turtle symbols
//! `+ - & ^ \ / | [ ] ! $`; `FF` is two modules. Their arguments follow in
//! parentheses without a space. Inside parentheses, and in conditions and
//! directives, are arithmetic expressions ([`Expr`]). Every error names the
//! 1-based line and column ([`Error::Parse`]).

use crate::error::{Error, Result};

/// The turtle's symbols besides letters (see `turtle.rs` for their meaning).
pub const TURTLE_SYMBOLS: &str = "+-&^\\/|[]!$";

/// Is `c` a character that can name a module?
pub fn is_module_symbol(c: char) -> bool {
    c.is_ascii_alphabetic() || TURTLE_SYMBOLS.contains(c)
}

/// A unary operator of an expression.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UnOp {
    Neg,
    Not,
}

/// A binary operator of an expression.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
    Pow,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

/// A built-in function. Trigonometric functions work in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Atan2,
    Sqrt,
    Exp,
    Log,
    Abs,
    Floor,
    Ceil,
    Min,
    Max,
    Pow,
    /// `rand(a, b)`: uniform in [a, b), drawn from the module's random stream.
    Rand,
}

impl Func {
    fn from_name(name: &str) -> Option<(Func, usize)> {
        Some(match name {
            "sin" => (Func::Sin, 1),
            "cos" => (Func::Cos, 1),
            "tan" => (Func::Tan, 1),
            "asin" => (Func::Asin, 1),
            "acos" => (Func::Acos, 1),
            "atan" => (Func::Atan, 1),
            "atan2" => (Func::Atan2, 2),
            "sqrt" => (Func::Sqrt, 1),
            "exp" => (Func::Exp, 1),
            "log" => (Func::Log, 1),
            "abs" => (Func::Abs, 1),
            "floor" => (Func::Floor, 1),
            "ceil" => (Func::Ceil, 1),
            "min" => (Func::Min, 2),
            "max" => (Func::Max, 2),
            "pow" => (Func::Pow, 2),
            "rand" => (Func::Rand, 2),
            _ => return None,
        })
    }
}

/// An arithmetic expression. Named constants are folded into numbers when
/// parsed, so only the predecessor's parameters remain as variables.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    Num(f64),
    /// The i-th parameter of the predecessor.
    Param(usize),
    Unary(UnOp, Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    Call(Func, Vec<Expr>),
}

/// A source of uniform numbers in [0, 1) for `rand()`.
pub trait Uniform {
    fn uniform(&mut self) -> f64;
}

/// An expression that must not draw random numbers: `rand()` there is refused by the parser.
struct NoRandom;

impl Uniform for NoRandom {
    fn uniform(&mut self) -> f64 {
        unreachable!("constant expressions contain no rand()")
    }
}

fn truth(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

impl Expr {
    /// The value of the expression for predecessor parameters `params`.
    pub fn eval(&self, params: &[f64], rng: &mut dyn Uniform) -> f64 {
        match self {
            Expr::Num(v) => *v,
            Expr::Param(i) => params[*i],
            Expr::Unary(op, a) => {
                let a = a.eval(params, rng);
                match op {
                    UnOp::Neg => -a,
                    UnOp::Not => truth(a == 0.0),
                }
            }
            Expr::Binary(op, a, b) => {
                // Logical operators short-circuit, like C.
                let x = a.eval(params, rng);
                match op {
                    BinOp::And => return truth(x != 0.0 && b.eval(params, rng) != 0.0),
                    BinOp::Or => return truth(x != 0.0 || b.eval(params, rng) != 0.0),
                    _ => {}
                }
                let y = b.eval(params, rng);
                match op {
                    BinOp::Add => x + y,
                    BinOp::Sub => x - y,
                    BinOp::Mul => x * y,
                    BinOp::Div => x / y,
                    BinOp::Rem => x % y,
                    BinOp::Pow => x.powf(y),
                    BinOp::Lt => truth(x < y),
                    BinOp::Le => truth(x <= y),
                    BinOp::Gt => truth(x > y),
                    BinOp::Ge => truth(x >= y),
                    BinOp::Eq => truth(x == y),
                    BinOp::Ne => truth(x != y),
                    BinOp::And | BinOp::Or => unreachable!(),
                }
            }
            Expr::Call(f, args) => {
                let a = |i: usize, rng: &mut dyn Uniform| args[i].eval(params, rng);
                let x = a(0, rng);
                match f {
                    Func::Sin => x.to_radians().sin(),
                    Func::Cos => x.to_radians().cos(),
                    Func::Tan => x.to_radians().tan(),
                    Func::Asin => x.asin().to_degrees(),
                    Func::Acos => x.acos().to_degrees(),
                    Func::Atan => x.atan().to_degrees(),
                    Func::Atan2 => x.atan2(a(1, rng)).to_degrees(),
                    Func::Sqrt => x.sqrt(),
                    Func::Exp => x.exp(),
                    Func::Log => x.ln(),
                    Func::Abs => x.abs(),
                    Func::Floor => x.floor(),
                    Func::Ceil => x.ceil(),
                    Func::Min => x.min(a(1, rng)),
                    Func::Max => x.max(a(1, rng)),
                    Func::Pow => x.powf(a(1, rng)),
                    Func::Rand => {
                        let hi = a(1, rng);
                        x + (hi - x) * rng.uniform()
                    }
                }
            }
        }
    }

    /// Does the expression call `rand()` anywhere?
    pub fn uses_random(&self) -> bool {
        match self {
            Expr::Num(_) | Expr::Param(_) => false,
            Expr::Unary(_, a) => a.uses_random(),
            Expr::Binary(_, a, b) => a.uses_random() || b.uses_random(),
            Expr::Call(f, args) => *f == Func::Rand || args.iter().any(Expr::uses_random),
        }
    }
}

/// One module of a successor (or of the axiom): its symbol and argument expressions.
#[derive(Debug, Clone, PartialEq)]
pub struct ModuleTemplate {
    pub symbol: u8,
    pub args: Vec<Expr>,
}

/// One stochastic alternative of a production: its probability and successor.
#[derive(Debug, Clone, PartialEq)]
pub struct Alternative {
    pub probability: f64,
    pub successor: Vec<ModuleTemplate>,
}

/// A production `left < pred(params) > right : condition -> (p1) succ1 -> (p2) succ2 ...`.
///
/// It applies to a module with the same symbol and the same number of
/// parameters whose condition holds (ABOP §1.10), and whose neighbours match
/// the optional left and right contexts (ABOP §1.8, one module each); of
/// several such productions the first written applies. Its alternatives are
/// chosen with their probabilities (ABOP §1.7), which sum to 1. Expressions
/// see the left context's parameters, then the predecessor's, then the right
/// context's.
#[derive(Debug, Clone, PartialEq)]
pub struct Production {
    pub predecessor: u8,
    pub arity: usize,
    /// Left context: symbol and number of parameters.
    pub left: Option<(u8, usize)>,
    /// Right context: symbol and number of parameters.
    pub right: Option<(u8, usize)>,
    pub condition: Option<Expr>,
    pub alternatives: Vec<Alternative>,
    /// Where the production starts in the text (1-based), for messages.
    pub line: usize,
    /// Does choosing or evaluating it need random numbers?
    pub random: bool,
}

/// The turtle's settings, from the grammar's directives (see `turtle.rs`).
#[derive(Debug, Clone, PartialEq)]
pub struct TurtleSettings {
    /// Default turning angle of `+ - & ^ \ /` [deg].
    pub angle_deg: f64,
    /// Default length of `F` and `f` [m].
    pub step: f64,
    /// Initial branch radius [m].
    pub radius: f64,
    /// Factor by which `!` without an argument multiplies the radius.
    pub radius_ratio: f64,
    /// Default leaf length (along the heading) and width [m].
    pub leaf_length: f64,
    pub leaf_width: f64,
    /// Tropism direction (world frame) and elasticity (ABOP §2.2); elasticity 0 = none.
    pub tropism: [f64; 3],
    pub elasticity: f64,
}

impl Default for TurtleSettings {
    fn default() -> Self {
        TurtleSettings {
            angle_deg: 90.0,
            step: 1.0,
            radius: 0.05,
            radius_ratio: 0.7,
            leaf_length: 0.1,
            leaf_width: 0.05,
            tropism: [0.0, 0.0, -1.0],
            elasticity: 0.0,
        }
    }
}

/// The default limit on the number of modules of a derived string.
pub const DEFAULT_MAX_MODULES: usize = 5_000_000;

/// The largest limit on the number of modules a grammar's `max_modules`
/// directive, or a caller overriding it, may set (1e9).
pub const MAX_MODULES: usize = 1_000_000_000;

/// A parsed L-system.
#[derive(Debug, Clone, PartialEq)]
pub struct Grammar {
    pub axiom: Vec<ModuleTemplate>,
    /// The line of the `axiom:` directive (1-based).
    pub axiom_line: usize,
    pub productions: Vec<Production>,
    /// Number of derivation steps.
    pub depth: usize,
    pub max_modules: usize,
    pub turtle: TurtleSettings,
    /// Symbols skipped when looking for contexts (`ignore:`), by ASCII code.
    pub ignore: Vec<bool>,
    /// Does any production have a context?
    pub has_context: bool,
    /// Productions by predecessor symbol (ASCII), in the order written.
    by_symbol: Vec<Vec<usize>>,
}

impl Grammar {
    /// Parses `.lsys` text (a byte-order mark that starts it, as some
    /// editors write one, is skipped).
    pub fn parse(text: &str) -> Result<Grammar> {
        Parser::new(text.strip_prefix('\u{feff}').unwrap_or(text)).grammar()
    }

    /// The productions whose predecessor is `symbol`, in the order written.
    #[inline]
    pub fn productions_for(&self, symbol: u8) -> &[usize] {
        &self.by_symbol[symbol as usize]
    }
}

/// A recursive-descent parser over the text, keeping line and column.
struct Parser<'a> {
    chars: Vec<char>,
    pos: usize,
    line: usize,
    col: usize,
    constants: Vec<(String, f64)>,
    params: Vec<String>,
    /// Every module written in the axiom and successors, for the argument
    /// checks once all productions are known.
    written: Vec<Written>,
    _text: &'a str,
}

/// A module as written: symbol, number of arguments, where, and (for `L`)
/// whether its length or width is the constant 0.
struct Written {
    symbol: u8,
    args: usize,
    line: usize,
    column: usize,
    zero_leaf: bool,
}

/// The most arguments the turtle reads of `symbol` (None: a letter it does
/// not draw, which may carry any): `L(l, w)`, one for `F f + - & ^ \ / !`.
pub fn turtle_arguments(symbol: u8) -> Option<usize> {
    match symbol {
        b'L' => Some(2),
        b'F' | b'f' | b'+' | b'-' | b'&' | b'^' | b'\\' | b'/' | b'!' => Some(1),
        b'|' | b'$' | b'[' | b']' => Some(0),
        _ => None,
    }
}

type PResult<T> = Result<T>;

const KEYWORDS: &[&str] = &[
    "axiom",
    "depth",
    "angle",
    "step",
    "radius",
    "radius_ratio",
    "leaf",
    "tropism",
    "max_modules",
    "ignore",
    "define",
];

impl<'a> Parser<'a> {
    fn new(text: &'a str) -> Self {
        Parser {
            chars: text.chars().collect(),
            pos: 0,
            line: 1,
            col: 1,
            constants: vec![("pi".into(), 180.0_f64.to_radians())],
            params: Vec::new(),
            written: Vec::new(),
            _text: text,
        }
    }

    fn error<T>(&self, message: impl Into<String>) -> PResult<T> {
        Err(self.error_at(self.line, self.col, message))
    }

    fn error_at(&self, line: usize, column: usize, message: impl Into<String>) -> Error {
        Error::Parse {
            line,
            column,
            message: message.into(),
        }
    }

    fn peek(&self) -> Option<char> {
        self.chars.get(self.pos).copied()
    }

    fn peek2(&self) -> Option<char> {
        self.chars.get(self.pos + 1).copied()
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.pos += 1;
        if c == '\n' {
            self.line += 1;
            self.col = 1;
        } else {
            self.col += 1;
        }
        Some(c)
    }

    /// Skips blanks and a comment, not the end of the line.
    fn skip_blanks(&mut self) {
        while let Some(c) = self.peek() {
            if c == ' ' || c == '\t' || c == '\r' {
                self.bump();
            } else if c == '#' {
                while let Some(c) = self.peek() {
                    if c == '\n' {
                        break;
                    }
                    self.bump();
                }
            } else {
                break;
            }
        }
    }

    /// Skips blanks, comments and line ends.
    fn skip_lines(&mut self) {
        loop {
            self.skip_blanks();
            if self.peek() == Some('\n') {
                self.bump();
            } else {
                break;
            }
        }
    }

    fn at_line_end(&mut self) -> bool {
        self.skip_blanks();
        matches!(self.peek(), None | Some('\n'))
    }

    fn expect_line_end(&mut self) -> PResult<()> {
        if self.at_line_end() {
            Ok(())
        } else {
            let c = self.peek().unwrap_or(' ');
            self.error(format!("unexpected '{c}'; expected the end of the line"))
        }
    }

    fn expect(&mut self, c: char, what: &str) -> PResult<()> {
        self.skip_blanks();
        if self.peek() == Some(c) {
            self.bump();
            Ok(())
        } else {
            match self.peek() {
                None | Some('\n') => {
                    self.error(format!("expected {what}, found the end of the line"))
                }
                Some(found) => self.error(format!("expected {what}, found '{found}'")),
            }
        }
    }

    fn identifier(&mut self) -> Option<String> {
        let c = self.peek()?;
        if !(c.is_ascii_alphabetic() || c == '_') {
            return None;
        }
        let mut s = String::new();
        while let Some(c) = self.peek() {
            if c.is_ascii_alphanumeric() || c == '_' {
                s.push(c);
                self.bump();
            } else {
                break;
            }
        }
        Some(s)
    }

    /// Looks ahead for `word :` or `word =` or `define`, a directive, at a line start.
    fn directive_ahead(&self) -> Option<String> {
        let mut i = self.pos;
        let mut word = String::new();
        while let Some(&c) = self.chars.get(i) {
            if c.is_ascii_alphanumeric() || c == '_' {
                word.push(c);
                i += 1;
            } else {
                break;
            }
        }
        if word.len() < 2 {
            return None;
        }
        if word == "define" {
            return Some(word);
        }
        while let Some(&c) = self.chars.get(i) {
            if c == ' ' || c == '\t' {
                i += 1;
            } else {
                break;
            }
        }
        match self.chars.get(i) {
            Some(':') | Some('=') => Some(word),
            _ => None,
        }
    }

    fn grammar(mut self) -> PResult<Grammar> {
        let mut axiom: Option<(Vec<ModuleTemplate>, usize)> = None;
        let mut depth: Option<usize> = None;
        // The line of each directive met (a second one would silently win).
        let mut seen: Vec<(String, usize)> = Vec::new();
        // The line of each constant defined (a second definition would
        // silently replace it, for the lines after it only).
        let mut defined: Vec<(String, usize)> = Vec::new();
        let mut max_modules = DEFAULT_MAX_MODULES;
        let mut turtle = TurtleSettings::default();
        let mut productions: Vec<Production> = Vec::new();
        let mut ignore = vec![false; 128];
        loop {
            self.skip_lines();
            if self.peek().is_none() {
                break;
            }
            let (line, col) = (self.line, self.col);
            if let Some(word) = self.directive_ahead() {
                self.identifier();
                if !KEYWORDS.contains(&word.as_str()) {
                    return Err(self.error_at(
                        line,
                        col,
                        format!("unknown directive '{word}'; known: {}", KEYWORDS.join(", ")),
                    ));
                }
                if word == "define" {
                    self.skip_blanks();
                    let (nl, nc) = (self.line, self.col);
                    let Some(name) = self.identifier() else {
                        return self.error("expected a constant name after 'define'");
                    };
                    if Func::from_name(&name).is_some() {
                        return Err(self.error_at(nl, nc, format!("'{name}' is a function name")));
                    }
                    if let Some((_, first)) = defined.iter().find(|(n, _)| *n == name) {
                        return Err(self.error_at(
                            nl,
                            nc,
                            format!("'{name}' is defined twice (first on line {first})"),
                        ));
                    }
                    defined.push((name.clone(), line));
                    self.expect('=', "'='")?;
                    let v = self.constant_expr()?;
                    self.constants.push((name, v));
                    self.expect_line_end()?;
                    continue;
                }
                if let Some((_, first)) = seen.iter().find(|(w, _)| *w == word) {
                    return Err(self.error_at(
                        line,
                        col,
                        format!("a second '{word}' (the first is on line {first})"),
                    ));
                }
                seen.push((word.clone(), line));
                self.skip_blanks();
                if !matches!(self.peek(), Some(':') | Some('=')) {
                    return self.error(format!("expected ':' after '{word}'"));
                }
                self.bump();
                match word.as_str() {
                    "axiom" => {
                        self.params.clear();
                        let a = self.successor()?;
                        if a.is_empty() {
                            return Err(self.error_at(line, col, "the axiom is empty"));
                        }
                        axiom = Some((a, line));
                    }
                    "ignore" => loop {
                        self.skip_blanks();
                        match self.peek() {
                            None | Some('\n') => break,
                            Some(c) if is_module_symbol(c) && c != '[' && c != ']' => {
                                ignore[c as usize] = true;
                                self.bump();
                            }
                            Some(c) => {
                                return self
                                    .error(format!("'{c}' cannot be ignored (not a module)"))
                            }
                        }
                    },
                    "depth" => {
                        let v = self.constant_expr()?;
                        if !((0.0..=1000.0).contains(&v) && v.fract() == 0.0) {
                            return Err(self.error_at(
                                line,
                                col,
                                format!("depth must be a whole number in [0, 1000], got {v}"),
                            ));
                        }
                        depth = Some(v as usize);
                    }
                    "max_modules" => {
                        let v = self.constant_expr()?;
                        if !((1.0..=MAX_MODULES as f64).contains(&v) && v.fract() == 0.0) {
                            return Err(self.error_at(
                                line,
                                col,
                                format!("max_modules must be a whole number in [1, 1e9], got {v}"),
                            ));
                        }
                        max_modules = v as usize;
                    }
                    "angle" => turtle.angle_deg = self.positive(line, col, "angle", true)?,
                    "step" => turtle.step = self.positive(line, col, "step", false)?,
                    "radius" => turtle.radius = self.positive(line, col, "radius", true)?,
                    "radius_ratio" => {
                        turtle.radius_ratio = self.positive(line, col, "radius_ratio", true)?
                    }
                    "leaf" => {
                        turtle.leaf_length = self.positive(line, col, "leaf length", false)?;
                        self.expect(',', "',' and the leaf width")?;
                        turtle.leaf_width = self.positive(line, col, "leaf width", false)?;
                    }
                    "tropism" => {
                        let mut v = [0.0; 3];
                        for (i, x) in v.iter_mut().enumerate() {
                            if i > 0 {
                                self.expect(',', "',' between the tropism components")?;
                            }
                            *x = self.constant_expr()?;
                        }
                        if v.iter().map(|x| x * x).sum::<f64>() == 0.0 {
                            return Err(self.error_at(line, col, "the tropism direction is zero"));
                        }
                        self.expect(',', "',' and the elasticity")?;
                        // The heading turns by e |H x T| towards T: past 1 it
                        // overshoots T (by more than it was off, past 2), so a
                        // branch zig-zags across the direction it should bend to.
                        turtle.elasticity = self.fraction(
                            "the tropism elasticity",
                            " (the heading turns by e |H x T| towards T: past 1 it turns past T)",
                        )?;
                        turtle.tropism = v;
                    }
                    _ => unreachable!(),
                }
                self.expect_line_end()?;
            } else {
                productions.push(self.production()?);
            }
        }
        let Some((axiom, axiom_line)) = axiom else {
            return Err(self.error_at(self.line, self.col, "the grammar has no 'axiom:'"));
        };
        self.check_arguments(&productions)?;
        let mut by_symbol = vec![Vec::new(); 128];
        for (i, p) in productions.iter().enumerate() {
            by_symbol[p.predecessor as usize].push(i);
        }
        let has_context = productions
            .iter()
            .any(|p| p.left.is_some() || p.right.is_some());
        Ok(Grammar {
            axiom,
            axiom_line,
            productions,
            depth: depth.unwrap_or(0),
            max_modules,
            turtle,
            ignore,
            has_context,
            by_symbol,
        })
    }

    /// Refuses a module written with a number of arguments that neither a
    /// production of its symbol (as predecessor or context) nor the turtle
    /// takes: no production would match it, and the turtle would drop the
    /// extra ones, both silently. Also an `L` of constant length or width 0
    /// that no production rewrites: it could never draw a leaf.
    fn check_arguments(&self, productions: &[Production]) -> PResult<()> {
        for w in &self.written {
            let symbol = w.symbol;
            let mut taken: Vec<(usize, usize)> = Vec::new(); // (arguments, line)
            for p in productions {
                let sides = [Some((p.predecessor, p.arity)), p.left, p.right];
                for (c, n) in sides.into_iter().flatten() {
                    if c == symbol && !taken.iter().any(|t| t.0 == n) {
                        taken.push((n, p.line));
                    }
                }
            }
            let name = symbol as char;
            let plural = |n: usize| if n == 1 { "" } else { "s" };
            let turtle = turtle_arguments(symbol);
            let by_rule = taken.iter().any(|t| t.0 == w.args);
            let by_turtle = turtle.is_some_and(|most| w.args <= most);
            // A letter no production names and the turtle does not draw is a
            // marker: any arguments.
            let free = turtle.is_none() && taken.is_empty();
            if !(by_rule || by_turtle || free) {
                let rules = taken
                    .iter()
                    .map(|(n, line)| format!("{n} (line {line})"))
                    .collect::<Vec<_>>()
                    .join(", ");
                let what = match (turtle, rules.is_empty()) {
                    (Some(most), true) => {
                        format!("the turtle reads at most {most}: it would drop the rest")
                    }
                    (Some(most), false) => format!(
                        "its productions take {rules} and the turtle reads at most {most}: no \
                         production would match it and the turtle would drop the rest"
                    ),
                    (None, _) => format!("its productions take {rules}: none would match it"),
                };
                return Err(self.error_at(
                    w.line,
                    w.column,
                    format!(
                        "module '{name}' is given {} argument{}, but {what}",
                        w.args,
                        plural(w.args)
                    ),
                ));
            }
            if w.zero_leaf && taken.is_empty() {
                return Err(self.error_at(
                    w.line,
                    w.column,
                    "this L has a constant length or width of 0 m and no production rewrites \
                     L, so it never draws a leaf; L(l, w) is a leaf of length l and width w \
                     [m] (L alone takes the 'leaf' directive's size)",
                ));
            }
        }
        Ok(())
    }

    fn positive(&mut self, line: usize, col: usize, what: &str, zero_ok: bool) -> PResult<f64> {
        let v = self.constant_expr()?;
        if v > 0.0 || (zero_ok && v == 0.0) {
            Ok(v)
        } else {
            let bound = if zero_ok { ">= 0" } else { "> 0" };
            Err(self.error_at(line, col, format!("{what} must be {bound}, got {v}")))
        }
    }

    /// A constant expression in [0, 1]; out of it, an error at the
    /// expression naming `what` (and saying `why`).
    fn fraction(&mut self, what: &str, why: &str) -> PResult<f64> {
        self.skip_blanks();
        let (line, col) = (self.line, self.col);
        let v = self.constant_expr()?;
        if !(0.0..=1.0).contains(&v) {
            return Err(self.error_at(
                line,
                col,
                format!("{what} must lie in [0, 1], got {v}{why}"),
            ));
        }
        Ok(v)
    }

    /// An expression without parameters, evaluated now.
    fn constant_expr(&mut self) -> PResult<f64> {
        let saved = std::mem::take(&mut self.params);
        let (line, col) = (self.line, self.col);
        let e = self.expr();
        self.params = saved;
        let e = e?;
        if e.uses_random() {
            return Err(self.error_at(line, col, "rand() is not allowed in a constant"));
        }
        let v = e.eval(&[], &mut NoRandom);
        if !v.is_finite() {
            return Err(self.error_at(line, col, format!("the value is not finite ({v})")));
        }
        Ok(v)
    }

    /// A module of a predecessor or context with its formal parameters, which
    /// are appended to `self.params`: (symbol, number of parameters).
    fn formal_module(&mut self, what: &str) -> PResult<(u8, usize)> {
        let c = self.peek().unwrap_or(' ');
        if !is_module_symbol(c) {
            return self.error(format!(
                "expected a directive or a production; '{c}' cannot name a module"
            ));
        }
        if what != "predecessor" && (c == '[' || c == ']') {
            return self.error(format!("a {what} cannot be a bracket"));
        }
        self.bump();
        let before = self.params.len();
        if self.peek() == Some('(') {
            self.bump();
            loop {
                self.skip_blanks();
                let Some(name) = self.identifier() else {
                    return self.error("expected a parameter name");
                };
                if self.params.contains(&name) {
                    return self.error(format!("parameter '{name}' appears twice"));
                }
                self.params.push(name);
                self.skip_blanks();
                match self.bump() {
                    Some(',') => continue,
                    Some(')') => break,
                    _ => return self.error("expected ',' or ')' in the parameter list"),
                }
            }
        }
        Ok((c as u8, self.params.len() - before))
    }

    fn production(&mut self) -> PResult<Production> {
        let (line, col) = (self.line, self.col);
        // [left <] predecessor [> right], with their formal parameters.
        self.params.clear();
        let first = self.formal_module("predecessor")?;
        self.skip_blanks();
        let (left, (c, arity)) = if self.peek() == Some('<') {
            self.bump();
            self.skip_blanks();
            if first.0 == b'[' || first.0 == b']' {
                return Err(self.error_at(line, col, "a left context cannot be a bracket"));
            }
            (Some(first), self.formal_module("predecessor")?)
        } else {
            (None, first)
        };
        self.skip_blanks();
        let mut right = None;
        if self.peek() == Some('>') {
            self.bump();
            self.skip_blanks();
            right = Some(self.formal_module("right context")?);
            self.skip_blanks();
        }
        let c = c as char;
        let mut condition = None;
        if self.peek() == Some(':') {
            self.bump();
            condition = Some(self.expr()?);
        }
        let mut alternatives: Vec<(usize, usize, Option<f64>, Vec<ModuleTemplate>)> = Vec::new();
        loop {
            self.skip_blanks();
            if alternatives.is_empty() && self.peek() == Some('\n') {
                // The first alternative may start on the next line.
                let save = (self.pos, self.line, self.col);
                self.skip_lines();
                if !(self.peek() == Some('-') && self.peek2() == Some('>')) {
                    (self.pos, self.line, self.col) = save;
                }
            }
            if !(self.peek() == Some('-') && self.peek2() == Some('>')) {
                if alternatives.is_empty() {
                    return self.error("expected '->' (or ':' and a condition)");
                }
                break;
            }
            let (al, ac) = (self.line, self.col);
            self.bump();
            self.bump();
            self.skip_blanks();
            let mut p = None;
            if self.peek() == Some('(') {
                self.bump();
                p = Some(self.fraction("a probability", "")?);
                self.expect(')', "')' after the probability")?;
            }
            let succ = self.successor()?;
            alternatives.push((al, ac, p, succ));
            // Another alternative may follow on the next line, starting with '->'.
            let save = (self.pos, self.line, self.col);
            self.skip_lines();
            if !(self.peek() == Some('-') && self.peek2() == Some('>')) {
                (self.pos, self.line, self.col) = save;
                break;
            }
        }
        let given = alternatives.iter().filter(|a| a.2.is_some()).count();
        if alternatives.len() > 1 && given != alternatives.len() {
            let (al, ac, ..) = alternatives.iter().find(|a| a.2.is_none()).unwrap();
            return Err(self.error_at(
                *al,
                *ac,
                "each of several alternatives needs a probability '(p)' after '->'",
            ));
        }
        let total: f64 = alternatives.iter().map(|a| a.2.unwrap_or(1.0)).sum();
        if (total - 1.0).abs() > 1e-6 {
            return Err(self.error_at(
                line,
                col,
                format!("the probabilities of the alternatives sum to {total}, not 1"),
            ));
        }
        let alternatives: Vec<Alternative> = alternatives
            .into_iter()
            .map(|(_, _, p, successor)| Alternative {
                probability: p.unwrap_or(1.0) / total,
                successor,
            })
            .collect();
        let random = alternatives.len() > 1
            || condition.as_ref().is_some_and(Expr::uses_random)
            || alternatives.iter().any(|a| {
                a.successor
                    .iter()
                    .any(|m| m.args.iter().any(Expr::uses_random))
            });
        Ok(Production {
            predecessor: c as u8,
            arity,
            left,
            right,
            condition,
            alternatives,
            line,
            random,
        })
    }

    /// A successor (or axiom): modules up to the end of the line.
    fn successor(&mut self) -> PResult<Vec<ModuleTemplate>> {
        let mut out = Vec::new();
        let mut open: Vec<(usize, usize)> = Vec::new();
        loop {
            self.skip_blanks();
            let Some(c) = self.peek() else { break };
            if c == '\n' || (c == '-' && self.peek2() == Some('>')) {
                break;
            }
            if !is_module_symbol(c) {
                return self.error(format!("'{c}' cannot name a module"));
            }
            match c {
                '[' => open.push((self.line, self.col)),
                ']' if open.pop().is_none() => {
                    return self.error("']' without a matching '['");
                }
                _ => {}
            }
            let (line, column) = (self.line, self.col);
            self.bump();
            let mut args = Vec::new();
            if self.peek() == Some('(') {
                self.bump();
                loop {
                    args.push(self.expr()?);
                    self.skip_blanks();
                    match self.peek() {
                        Some(',') => {
                            self.bump();
                        }
                        Some(')') => {
                            self.bump();
                            break;
                        }
                        _ => return self.error("expected ',' or ')' in the argument list"),
                    }
                }
            }
            let zero = |e: &Expr| matches!(e, Expr::Num(v) if *v == 0.0);
            self.written.push(Written {
                symbol: c as u8,
                args: args.len(),
                line,
                column,
                zero_leaf: c == 'L' && args.iter().take(2).any(zero),
            });
            out.push(ModuleTemplate {
                symbol: c as u8,
                args,
            });
        }
        if let Some((l, c)) = open.pop() {
            return Err(self.error_at(l, c, "'[' without a matching ']'"));
        }
        Ok(out)
    }

    // Expressions, lowest precedence first.

    fn expr(&mut self) -> PResult<Expr> {
        let mut a = self.and_expr()?;
        loop {
            self.skip_blanks();
            if self.peek() == Some('|') && self.peek2() == Some('|') {
                self.bump();
                self.bump();
                let b = self.and_expr()?;
                a = Expr::Binary(BinOp::Or, Box::new(a), Box::new(b));
            } else {
                return Ok(a);
            }
        }
    }

    fn and_expr(&mut self) -> PResult<Expr> {
        let mut a = self.cmp_expr()?;
        loop {
            self.skip_blanks();
            if self.peek() == Some('&') && self.peek2() == Some('&') {
                self.bump();
                self.bump();
                let b = self.cmp_expr()?;
                a = Expr::Binary(BinOp::And, Box::new(a), Box::new(b));
            } else {
                return Ok(a);
            }
        }
    }

    fn cmp_expr(&mut self) -> PResult<Expr> {
        let a = self.add_expr()?;
        self.skip_blanks();
        let op = match (self.peek(), self.peek2()) {
            (Some('<'), Some('=')) => Some((BinOp::Le, 2)),
            (Some('>'), Some('=')) => Some((BinOp::Ge, 2)),
            (Some('='), Some('=')) => Some((BinOp::Eq, 2)),
            (Some('!'), Some('=')) => Some((BinOp::Ne, 2)),
            (Some('<'), _) => Some((BinOp::Lt, 1)),
            (Some('>'), _) => Some((BinOp::Gt, 1)),
            _ => None,
        };
        let Some((op, n)) = op else { return Ok(a) };
        for _ in 0..n {
            self.bump();
        }
        let b = self.add_expr()?;
        Ok(Expr::Binary(op, Box::new(a), Box::new(b)))
    }

    fn add_expr(&mut self) -> PResult<Expr> {
        let mut a = self.mul_expr()?;
        loop {
            self.skip_blanks();
            let op = match (self.peek(), self.peek2()) {
                (Some('+'), _) => BinOp::Add,
                // '->' ends a condition.
                (Some('-'), Some(c)) if c != '>' => BinOp::Sub,
                _ => return Ok(a),
            };
            self.bump();
            let b = self.mul_expr()?;
            a = fold(Expr::Binary(op, Box::new(a), Box::new(b)));
        }
    }

    fn mul_expr(&mut self) -> PResult<Expr> {
        let mut a = self.unary_expr()?;
        loop {
            self.skip_blanks();
            let op = match self.peek() {
                Some('*') => BinOp::Mul,
                Some('/') => BinOp::Div,
                Some('%') => BinOp::Rem,
                _ => return Ok(a),
            };
            self.bump();
            let b = self.unary_expr()?;
            a = fold(Expr::Binary(op, Box::new(a), Box::new(b)));
        }
    }

    fn unary_expr(&mut self) -> PResult<Expr> {
        self.skip_blanks();
        match (self.peek(), self.peek2()) {
            (Some('-'), _) => {
                self.bump();
                let a = self.unary_expr()?;
                Ok(fold(Expr::Unary(UnOp::Neg, Box::new(a))))
            }
            (Some('+'), _) => {
                self.bump();
                self.unary_expr()
            }
            (Some('!'), c) if c != Some('=') => {
                self.bump();
                let a = self.unary_expr()?;
                Ok(fold(Expr::Unary(UnOp::Not, Box::new(a))))
            }
            _ => self.pow_expr(),
        }
    }

    fn pow_expr(&mut self) -> PResult<Expr> {
        let a = self.atom()?;
        self.skip_blanks();
        if self.peek() == Some('^') {
            self.bump();
            let b = self.unary_expr()?;
            return Ok(fold(Expr::Binary(BinOp::Pow, Box::new(a), Box::new(b))));
        }
        Ok(a)
    }

    fn atom(&mut self) -> PResult<Expr> {
        self.skip_blanks();
        let (line, col) = (self.line, self.col);
        match self.peek() {
            Some(c) if c.is_ascii_digit() || c == '.' => self.number(),
            Some('(') => {
                self.bump();
                let e = self.expr()?;
                self.expect(')', "')'")?;
                Ok(e)
            }
            Some(c) if c.is_ascii_alphabetic() || c == '_' => {
                let name = self.identifier().unwrap();
                self.skip_blanks();
                if self.peek() == Some('(') {
                    let Some((f, n)) = Func::from_name(&name) else {
                        return Err(self.error_at(line, col, format!("unknown function '{name}'")));
                    };
                    self.bump();
                    let mut args = Vec::new();
                    loop {
                        args.push(self.expr()?);
                        self.skip_blanks();
                        match self.bump() {
                            Some(',') => continue,
                            Some(')') => break,
                            _ => {
                                return self.error("expected ',' or ')' after a function argument")
                            }
                        }
                    }
                    if args.len() != n {
                        return Err(self.error_at(
                            line,
                            col,
                            format!("{name}() takes {n} argument(s), got {}", args.len()),
                        ));
                    }
                    return Ok(fold(Expr::Call(f, args)));
                }
                if let Some(i) = self.params.iter().position(|p| *p == name) {
                    return Ok(Expr::Param(i));
                }
                if let Some((_, v)) = self.constants.iter().rev().find(|(n, _)| *n == name) {
                    return Ok(Expr::Num(*v));
                }
                Err(self.error_at(
                    line,
                    col,
                    format!("unknown name '{name}' (not a parameter or a defined constant)"),
                ))
            }
            None | Some('\n') => self.error("expected a value, found the end of the line"),
            Some(c) => self.error(format!("expected a value, found '{c}'")),
        }
    }

    fn number(&mut self) -> PResult<Expr> {
        let (line, col) = (self.line, self.col);
        let mut s = String::new();
        while let Some(c) = self.peek() {
            let exp_sign = (c == '-' || c == '+') && s.ends_with(['e', 'E']);
            if c.is_ascii_digit() || c == '.' || c == 'e' || c == 'E' || exp_sign {
                s.push(c);
                self.bump();
            } else {
                break;
            }
        }
        s.parse::<f64>()
            .map(Expr::Num)
            .map_err(|_| self.error_at(line, col, format!("'{s}' is not a number")))
    }
}

/// Folds an expression whose operands are all numbers (and that draws no random number).
fn fold(e: Expr) -> Expr {
    let constant = match &e {
        Expr::Unary(_, a) => matches!(**a, Expr::Num(_)),
        Expr::Binary(_, a, b) => matches!(**a, Expr::Num(_)) && matches!(**b, Expr::Num(_)),
        Expr::Call(f, args) => *f != Func::Rand && args.iter().all(|a| matches!(a, Expr::Num(_))),
        _ => false,
    };
    if constant {
        Expr::Num(e.eval(&[], &mut NoRandom))
    } else {
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_err(text: &str) -> (usize, usize, String) {
        match Grammar::parse(text) {
            Err(Error::Parse {
                line,
                column,
                message,
            }) => (line, column, message),
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    #[test]
    fn parses_a_parametric_stochastic_grammar() {
        let g = Grammar::parse(
            "# test\ndepth: 3\nangle: 22.5\ndefine R = 0.5 * 2 ^ 2\naxiom: A(1)\n\
             A(l) : l > 0.1 && l < 5\n  -> (0.25) F(l)[+A(l*R)]\n  -> (0.75) F(l) A(l/2)\n",
        )
        .unwrap();
        assert_eq!(g.depth, 3);
        assert_eq!(g.turtle.angle_deg, 22.5);
        assert_eq!(g.productions.len(), 1);
        let p = &g.productions[0];
        assert_eq!((p.predecessor, p.arity, p.line), (b'A', 1, 6));
        assert_eq!(p.alternatives.len(), 2);
        assert_eq!(p.alternatives[0].probability, 0.25);
        // R was folded: 0.5 * 2^2 = 2.
        let succ = &p.alternatives[0].successor;
        let symbols: String = succ.iter().map(|m| m.symbol as char).collect();
        assert_eq!(symbols, "F[+A]");
        assert_eq!(succ[3].args[0].eval(&[3.0], &mut NoRandom), 6.0);
        let cond = p.condition.as_ref().unwrap();
        assert_eq!(cond.eval(&[1.0], &mut NoRandom), 1.0);
        assert_eq!(cond.eval(&[0.05], &mut NoRandom), 0.0);
        assert_eq!(g.productions_for(b'A'), &[0]);
    }

    #[test]
    fn expressions_follow_the_usual_precedence() {
        let g = Grammar::parse(
            "define a = 1 + 2 * 3 - -2 ^ 2\ndefine b = (1 + 2) * 3 % 4\ndefine c = sin(30) + max(2, 3)\n\
             define d = 2 ^ 3 ^ 2\naxiom: F(a) F(b) F(c) F(d) F(1 < 2 || 0) F(!0 && 2 >= 3)",
        )
        .unwrap();
        let v: Vec<f64> = g
            .axiom
            .iter()
            .map(|m| m.args[0].eval(&[], &mut NoRandom))
            .collect();
        assert_eq!(v[0], 11.0);
        assert_eq!(v[1], 1.0);
        assert!((v[2] - 3.5).abs() < 1e-12);
        assert_eq!(v[3], 512.0);
        assert_eq!(v[4], 1.0);
        assert_eq!(v[5], 0.0);
    }

    #[test]
    fn parse_errors_name_line_and_column() {
        assert_eq!(parse_err("axiom: F\nF -> F(1,\n").0, 2);
        let (l, c, m) = parse_err("axiom: F\n\nA(x) : x > 1 -> F(y)\n");
        assert_eq!((l, c), (3, 19), "{m}");
        assert!(m.contains("unknown name 'y'"));
        let (l, c, _) = parse_err("axiom: F[+F\n");
        assert_eq!((l, c), (1, 9));
        let (l, c, m) = parse_err("axiom: F\ndepht: 3\n");
        assert_eq!((l, c), (2, 1));
        assert!(m.contains("unknown directive"));
        let (l, _, m) = parse_err("axiom: F\nF -> (0.5) FF\n  -> (0.2) F\n");
        assert_eq!(l, 2);
        assert!(m.contains("sum to 0.7"), "{m}");
        let (l, c, _) = parse_err("axiom: F\nF -> F % F\n");
        assert_eq!((l, c), (2, 8));
        let (_, _, m) = parse_err("depth: 2\n");
        assert!(m.contains("no 'axiom:'"));
        let (l, c, _) = parse_err("axiom: F\nF -> (0.5) FF\n  -> F\n");
        assert_eq!((l, c), (3, 3));
        // A constant defined twice (the second would replace it for the
        // lines after it only).
        let (l, c, m) = parse_err("define R = 1\naxiom: F(R)\ndefine R = 2\nF -> F(R)\n");
        assert_eq!((l, c), (3, 8), "{m}");
        assert!(m.contains("'R' is defined twice (first on line 1)"), "{m}");
    }

    #[test]
    fn a_byte_order_mark_before_the_grammar_is_skipped() {
        // Windows editors start UTF-8 files with U+FEFF, which is no module.
        let g = Grammar::parse("\u{feff}depth: 2\naxiom: F\n").unwrap();
        assert_eq!((g.depth, g.axiom.len()), (2, 1));
        // Its columns are those of the text after it.
        let (l, c, _) = parse_err("\u{feff}axiom: F(x)\n");
        assert_eq!((l, c), (1, 10));
    }

    #[test]
    fn a_tropism_elasticity_outside_0_to_1_is_refused_where_it_stands() {
        // Turning by e |H x T| moves a heading theta from T to theta - e sin theta:
        // for e > 1 that passes T when theta is small (e sin theta > theta).
        for (text, column, value) in [
            ("axiom: F\ntropism: 0, 0, -1, 1.5\n", 20, "1.5"),
            ("axiom: F\ntropism: 0, 0, -1,-0.1\n", 19, "-0.1"),
        ] {
            let (l, c, m) = parse_err(text);
            assert_eq!((l, c), (2, column), "{m}");
            assert!(
                m.contains(&format!("elasticity must lie in [0, 1], got {value}")),
                "{m}"
            );
        }
        assert!(Grammar::parse("axiom: F\ntropism: 0, 0, -1, 1\n").is_ok());
    }
}
