//! Stochastic, parametric derivation (ABOP §1.7 and §1.10).
//!
//! Each step rewrites every module of the string in parallel (in the L-system
//! sense): the first production whose symbol, number of parameters and
//! condition match replaces it; a module that no production matches is copied.
//!
//! Random numbers, for the choice between stochastic alternatives and for
//! `rand()` in conditions and arguments, come from a ChaCha8 stream keyed by
//! (seed, derivation step, module index): stream = step, word position =
//! module index << 16, for the module's first 32768 draws; a module drawing
//! more goes on in other streams (see [`ModuleStream`]), never in another
//! module's words. A module's draws therefore do not depend on any other
//! module nor on the order of evaluation, and the same grammar and seed give
//! the same string bit for bit.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use super::grammar::{Grammar, ModuleTemplate, Uniform, MAX_MODULES};
use crate::error::{Error, Result};

/// A string of modules, stored flat: the symbols, and the parameters of
/// module i in `params[param_start[i]..param_start[i + 1]]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModuleString {
    pub symbols: Vec<u8>,
    pub param_start: Vec<u32>,
    pub params: Vec<f64>,
}

impl ModuleString {
    fn new() -> Self {
        ModuleString {
            symbols: Vec::new(),
            param_start: vec![0],
            params: Vec::new(),
        }
    }

    /// The number of modules.
    pub fn len(&self) -> usize {
        self.symbols.len()
    }

    pub fn is_empty(&self) -> bool {
        self.symbols.is_empty()
    }

    /// The parameters of module `i`.
    #[inline]
    pub fn params_of(&self, i: usize) -> &[f64] {
        &self.params[self.param_start[i] as usize..self.param_start[i + 1] as usize]
    }

    fn push(&mut self, symbol: u8) {
        self.symbols.push(symbol);
        self.param_start.push(self.params.len() as u32);
    }

    /// The string as text, e.g. `F(1)[+A(0.5)]`, with `{}` formatting of numbers.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        for i in 0..self.len() {
            s.push(self.symbols[i] as char);
            let p = self.params_of(i);
            if !p.is_empty() {
                let args: Vec<String> = p.iter().map(|v| format!("{v}")).collect();
                s.push('(');
                s.push_str(&args.join(","));
                s.push(')');
            }
        }
        s
    }
}

/// The draws of one module in one ChaCha stream: its words run from
/// `index << 16` for 2^16 32-bit words, 2^15 draws of 64 bits.
const DRAWS_PER_RANGE: u64 = 1 << 15;

/// The random stream of one module in one step, created only when drawn from.
///
/// Its first [`DRAWS_PER_RANGE`] draws are the words `index << 16` on of the
/// step's stream; each further range of as many (range `r` >= 1) takes the
/// same words of stream `step + (r << 32)`, which no step uses (a depth is
/// at most 1000), so a module drawing more never reads another module's
/// words and every draw within the first range is what it always was. (The
/// ranges repeat after 2^32 of them, 2^47 draws of one module: days of
/// drawing, past any grammar.)
struct ModuleStream<'a> {
    base: &'a ChaCha8Rng,
    index: usize,
    rng: Option<ChaCha8Rng>,
    /// Draws taken so far.
    drawn: u64,
}

impl<'a> ModuleStream<'a> {
    fn new(base: &'a ChaCha8Rng, index: usize) -> Self {
        ModuleStream {
            base,
            index,
            rng: None,
            drawn: 0,
        }
    }
}

impl Uniform for ModuleStream<'_> {
    fn uniform(&mut self) -> f64 {
        let range = self.drawn / DRAWS_PER_RANGE;
        if self.drawn % DRAWS_PER_RANGE == 0 {
            let mut r = self.base.clone();
            if range > 0 {
                r.set_stream(self.base.get_stream().wrapping_add(range << 32));
            }
            r.set_word_pos((self.index as u128) << 16);
            self.rng = Some(r);
        }
        self.drawn += 1;
        let rng = self
            .rng
            .as_mut()
            .expect("positioned at the range's first draw");
        // 53 random bits into [0, 1).
        (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// The stream keyed by (seed, step).
fn step_stream(seed: u64, step: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(step);
    r
}

/// Where the modules [`emit`] writes come from: the axiom or the production
/// at that line (1-based), named when an argument is not finite.
#[derive(Clone, Copy)]
enum Origin {
    Axiom(usize),
    Production(usize),
}

impl std::fmt::Display for Origin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Origin::Axiom(line) => write!(f, "the axiom (line {line})"),
            Origin::Production(line) => write!(f, "the production at line {line}"),
        }
    }
}

/// Appends `templates`, evaluated with `params`, to `out`.
fn emit(
    out: &mut ModuleString,
    templates: &[ModuleTemplate],
    params: &[f64],
    rng: &mut dyn Uniform,
    origin: Origin,
) -> Result<()> {
    for m in templates {
        for a in &m.args {
            let v = a.eval(params, rng);
            if !v.is_finite() {
                return Err(Error::parameter(
                    "grammar",
                    format!(
                        "{origin} gives module '{}' a non-finite argument ({v})",
                        m.symbol as char
                    ),
                ));
            }
            out.params.push(v);
        }
        out.push(m.symbol);
    }
    Ok(())
}

fn limit_error(step: usize, max_modules: usize, before: usize) -> Error {
    Error::Limit {
        message: format!(
            "derivation step {step} would exceed max_modules = {max_modules} modules \
             (the string had {before} modules before it); lower the depth or raise max_modules"
        ),
    }
}

/// For each bracket the index of its partner (itself if unmatched); 0 elsewhere.
fn bracket_partners(symbols: &[u8]) -> Vec<usize> {
    let mut partner = vec![0; symbols.len()];
    let mut open = Vec::new();
    for (i, &s) in symbols.iter().enumerate() {
        match s {
            b'[' => {
                partner[i] = i;
                open.push(i);
            }
            b']' => {
                partner[i] = i;
                if let Some(j) = open.pop() {
                    partner[i] = j;
                    partner[j] = i;
                }
            }
            _ => {}
        }
    }
    partner
}

/// The left context of module i in a bracketed string (ABOP §1.8): the
/// previous module on the path towards the root, skipping whole branches
/// before it, the `[` that starts its own branch, and ignored symbols.
fn left_context(symbols: &[u8], partner: &[usize], ignore: &[bool], i: usize) -> Option<usize> {
    let mut j = i;
    while j > 0 {
        j -= 1;
        match symbols[j] {
            b']' => j = partner[j],
            b'[' => {}
            s if ignore[s as usize] => {}
            _ => return Some(j),
        }
    }
    None
}

/// The right context of module i: the next module on the same axis, skipping
/// branches that start after it and ignored symbols; none at the axis end.
fn right_context(symbols: &[u8], partner: &[usize], ignore: &[bool], i: usize) -> Option<usize> {
    let mut j = i + 1;
    while j < symbols.len() {
        match symbols[j] {
            b'[' if partner[j] > j => j = partner[j] + 1,
            b']' => return None,
            s if ignore[s as usize] => j += 1,
            b'[' => j += 1,
            _ => return Some(j),
        }
    }
    None
}

/// The axiom rewritten `steps` times (the grammar's depth if `None`), with the
/// grammar's module limit unless `max_modules` is given.
pub fn derive(
    grammar: &Grammar,
    seed: u64,
    steps: Option<usize>,
    max_modules: Option<usize>,
) -> Result<ModuleString> {
    derive_interruptible(grammar, seed, steps, max_modules, &|| false)
}

/// How many modules are rewritten between two calls of `interrupted`.
const CHECK_EVERY: usize = 1 << 16;

/// [`derive`], asking `interrupted` every 65536 modules whether to stop
/// (Ctrl-C from Python); stops with [`Error::Interrupted`].
pub fn derive_interruptible(
    grammar: &Grammar,
    seed: u64,
    steps: Option<usize>,
    max_modules: Option<usize>,
    interrupted: &dyn Fn() -> bool,
) -> Result<ModuleString> {
    let steps = steps.unwrap_or(grammar.depth);
    // The grammar's directive is bounded when parsed; an override is bounded
    // the same (a huge one let the string grow until the allocation aborted).
    if let Some(m) = max_modules.filter(|m| !(1..=MAX_MODULES).contains(m)) {
        return Err(Error::parameter(
            "max_modules",
            format!("must be a whole number in [1, 1e9], got {m}"),
        ));
    }
    let max_modules = max_modules.unwrap_or(grammar.max_modules);
    // The axiom's own random numbers use step 0; derivation steps are 1, 2, ...
    let base = step_stream(seed, 0);
    let mut current = ModuleString::new();
    let mut rng = ModuleStream::new(&base, 0);
    emit(
        &mut current,
        &grammar.axiom,
        &[],
        &mut rng,
        Origin::Axiom(grammar.axiom_line),
    )?;
    if current.len() > max_modules {
        return Err(limit_error(0, max_modules, 0));
    }
    let mut context_params: Vec<f64> = Vec::new();
    for step in 1..=steps {
        let base = step_stream(seed, step as u64);
        let partner = if grammar.has_context {
            bracket_partners(&current.symbols)
        } else {
            Vec::new()
        };
        let mut next = ModuleString::new();
        next.symbols.reserve(current.len() * 2);
        for i in 0..current.len() {
            if i % CHECK_EVERY == CHECK_EVERY - 1 && interrupted() {
                return Err(Error::Interrupted);
            }
            let symbol = current.symbols[i];
            let params = current.params_of(i);
            let mut rng = ModuleStream::new(&base, i);
            let mut applied = false;
            for &pi in grammar.productions_for(symbol) {
                let p = &grammar.productions[pi];
                if p.arity != params.len() {
                    continue;
                }
                // Contexts (ABOP §1.8): their parameters come before and after the module's own.
                let bound: &[f64] = if p.left.is_none() && p.right.is_none() {
                    params
                } else {
                    context_params.clear();
                    if let Some((symbol, arity)) = p.left {
                        match left_context(&current.symbols, &partner, &grammar.ignore, i) {
                            Some(j)
                                if current.symbols[j] == symbol
                                    && current.params_of(j).len() == arity =>
                            {
                                context_params.extend_from_slice(current.params_of(j))
                            }
                            _ => continue,
                        }
                    }
                    context_params.extend_from_slice(params);
                    if let Some((symbol, arity)) = p.right {
                        match right_context(&current.symbols, &partner, &grammar.ignore, i) {
                            Some(j)
                                if current.symbols[j] == symbol
                                    && current.params_of(j).len() == arity =>
                            {
                                context_params.extend_from_slice(current.params_of(j))
                            }
                            _ => continue,
                        }
                    }
                    &context_params
                };
                if let Some(c) = &p.condition {
                    // 0 is false, and so is NaN (0 / 0 > 1 is already 0).
                    let v = c.eval(bound, &mut rng);
                    if v == 0.0 || v.is_nan() {
                        continue;
                    }
                }
                // Choose an alternative: the first whose cumulative probability exceeds u.
                let mut alt = &p.alternatives[0];
                if p.alternatives.len() > 1 {
                    let u = rng.uniform();
                    let mut acc = 0.0;
                    for a in &p.alternatives {
                        acc += a.probability;
                        alt = a;
                        if u < acc {
                            break;
                        }
                    }
                }
                emit(
                    &mut next,
                    &alt.successor,
                    bound,
                    &mut rng,
                    Origin::Production(p.line),
                )?;
                applied = true;
                break;
            }
            if !applied {
                next.params.extend_from_slice(params);
                next.push(symbol);
            }
            if next.len() > max_modules {
                return Err(limit_error(step, max_modules, current.len()));
            }
        }
        current = next;
    }
    Ok(current)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn derive_text(text: &str, seed: u64) -> String {
        let g = Grammar::parse(text).unwrap();
        derive(&g, seed, None, None).unwrap().to_text()
    }

    #[test]
    fn algae_gives_fibonacci_lengths() {
        // ABOP §1.2: Lindenmayer's algae, a -> ab, b -> a; lengths are Fibonacci numbers.
        let g = Grammar::parse("axiom: a\na -> ab\nb -> a\n").unwrap();
        let lengths: Vec<usize> = (0..8)
            .map(|n| derive(&g, 1, Some(n), None).unwrap().len())
            .collect();
        assert_eq!(lengths, vec![1, 2, 3, 5, 8, 13, 21, 34]);
        assert_eq!(derive(&g, 1, Some(4), None).unwrap().to_text(), "abaababa");
    }

    #[test]
    fn parametric_productions_follow_conditions() {
        // ABOP §1.10.1 style: A(t) grows until t reaches 3.
        let s = derive_text(
            "depth: 5\naxiom: A(0)\nA(t) : t < 3 -> F(t) A(t + 1)\nA(t) : t >= 3 -> B\n",
            1,
        );
        assert_eq!(s, "F(0)F(1)F(2)B");
        // A production matches modules of its own number of parameters only.
        let two = "depth: 1\naxiom: A A(1)\nA(t) -> B\nA -> C\n";
        assert_eq!(derive_text(two, 1), "CB");
        // A condition that is NaN is false, as a comparison with NaN is.
        let nan = "depth: 1\naxiom: A(0)\nA(t) : t / t -> B\nA(t) : 1 -> C\n";
        assert_eq!(derive_text(nan, 1), "C");
    }

    #[test]
    fn derivation_is_deterministic_and_seeded() {
        let g =
            "depth: 6\naxiom: A\nA -> (0.5) AB -> (0.5) BA\nB -> (0.3) F(rand(0, 1)) -> (0.7) B\n";
        assert_eq!(derive_text(g, 7), derive_text(g, 7));
        assert_ne!(derive_text(g, 7), derive_text(g, 8));
    }

    #[test]
    fn a_module_drawing_past_its_word_range_does_not_repeat_the_next_modules_draws() {
        // Module i's draws start at ChaCha word i << 16: 2^16 32-bit words,
        // 32768 draws of 64 bits. A module drawing more read on into module
        // i + 1's words, so its draws 32768, 32769, ... were module i + 1's
        // first ones.
        let n = 32768 + 8;
        let text = format!(
            "depth: 1\naxiom: A A\nA -> {}\n",
            "B(rand(0, 1)) ".repeat(n)
        );
        let s = derive_text_params(&text, 5);
        assert_eq!(s.len(), 2 * n);
        let (first, second) = s.split_at(n);
        let seen: std::collections::HashSet<u64> = first.iter().map(|x| x.to_bits()).collect();
        assert_eq!(seen.len(), n, "module 0 repeats its own draws");
        let repeated = second
            .iter()
            .filter(|x| seen.contains(&x.to_bits()))
            .count();
        assert_eq!(repeated, 0, "module 1 draws what module 0 drew");
        // The draws past the range are uniform still: mean 1/2, sd 1/sqrt(12 n).
        let past: Vec<f64> = [&first[32768..], &second[32768..]].concat();
        let mean = past.iter().sum::<f64>() / past.len() as f64;
        assert!((mean - 0.5).abs() < 4.0 / (12.0 * past.len() as f64).sqrt());
    }

    fn derive_text_params(text: &str, seed: u64) -> Vec<f64> {
        let g = Grammar::parse(text).unwrap();
        derive(&g, seed, None, None).unwrap().params
    }

    #[test]
    fn stochastic_choice_frequencies_match_probabilities() {
        // 20000 independent choices; chi-square with 2 degrees of freedom: the 0.1 %
        // critical value is 13.82 (fixed seed, so the test is repeatable).
        let text = format!(
            "depth: 1\naxiom: {}\nA -> (0.2) a -> (0.3) b -> (0.5) c\n",
            "A".repeat(20000)
        );
        let s = derive_text(&text, 3);
        let counts = [b'a', b'b', b'c'].map(|c| s.bytes().filter(|&x| x == c).count());
        assert_eq!(counts.iter().sum::<usize>(), 20000);
        let expected = [4000.0, 6000.0, 10000.0];
        let chi2: f64 = counts
            .iter()
            .zip(expected)
            .map(|(&o, e)| (o as f64 - e).powi(2) / e)
            .sum();
        assert!(chi2 < 13.82, "chi2 = {chi2}, counts {counts:?}");
    }

    #[test]
    fn context_sensitive_signal_propagation() {
        // ABOP §1.8: b < a -> b, b -> a moves the signal b to the right.
        let g = "axiom: baaaa\nb < a -> b\nb -> a\n";
        let steps: Vec<String> = (0..5)
            .map(|n| {
                derive(&Grammar::parse(g).unwrap(), 1, Some(n), None)
                    .unwrap()
                    .to_text()
            })
            .collect();
        assert_eq!(steps, ["baaaa", "abaaa", "aabaa", "aaaba", "aaaab"]);
        // And to the left with a right context.
        let g = "axiom: aaaab\na > b -> b\nb -> a\n";
        let s = derive(&Grammar::parse(g).unwrap(), 1, Some(2), None).unwrap();
        assert_eq!(s.to_text(), "aabaa");
    }

    #[test]
    fn contexts_in_bracketed_strings_and_ignored_symbols() {
        // In A[B]C: C's left context is A (the branch [B] is skipped), B's is A
        // (into its branch), A's right context is C; + is ignored.
        let g = "depth: 1\nignore: +\naxiom: A(1) [ + B ] + C(2) D\n\
                 A(x) < C(y) -> X(x + y)\nA(x) < B -> Y(x)\nA(x) > C(y) -> Z(y)\nC(y) > E -> W\n";
        let s = derive_text(g, 1);
        assert_eq!(s, "Z(2)[+Y(1)]+X(3)D");
    }

    #[test]
    fn a_non_finite_argument_names_the_axiom_or_the_production() {
        let error = |text: &str| {
            derive(&Grammar::parse(text).unwrap(), 1, None, None)
                .unwrap_err()
                .to_string()
        };
        // sqrt(-1) is NaN, 1/0 infinite; the axiom is no production, nor on line 0.
        let e = error("# a comment\naxiom: F(sqrt(-1))\n");
        assert!(
            e.contains("the axiom (line 2) gives module 'F' a non-finite argument (NaN)"),
            "{e}"
        );
        let e = error("depth: 1\naxiom: A\nA -> F(1/0)\n");
        assert!(
            e.contains("the production at line 3 gives module 'F'"),
            "{e}"
        );
    }

    #[test]
    fn an_interrupt_stops_the_derivation() {
        let g = Grammar::parse("depth: 30\naxiom: F\nF -> FF\n").unwrap();
        let r = derive_interruptible(&g, 1, None, None, &|| true);
        assert_eq!(r, Err(Error::Interrupted));
        // Short strings finish before the first check.
        assert!(derive_interruptible(&g, 1, Some(10), None, &|| true).is_ok());
    }

    #[test]
    fn exceeding_the_module_limit_is_an_error() {
        let g = Grammar::parse("depth: 40\naxiom: F\nF -> FF\n").unwrap();
        match derive(&g, 1, None, Some(1000)) {
            Err(Error::Limit { message }) => assert!(message.contains("step 10"), "{message}"),
            other => panic!("expected a limit error, got {other:?}"),
        }
    }
}
