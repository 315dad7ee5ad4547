"""The L-system engine: parsing, derivation, randomness, limits (docs/lsystem.md)."""

import re

import numpy as np
import pytest

import polarplane as pp
from polarplane import _core

# Critical values of the chi-square distribution at the 0.1 % significance level
# (upper tail; standard tables, e.g. NIST/SEMATECH e-Handbook, table 1.3.6.7.4).
CHI2_999 = {2: 13.816, 9: 27.877}


def test_algae_lengths_are_fibonacci_numbers():
    # ABOP §1.2, Lindenmayer's algae: a -> ab, b -> a.
    text = "axiom: a\na -> ab\nb -> a\n"
    assert _core.lsystem_derive(text, 1, depth=5) == "abaababaabaab"
    lengths = [len(_core.lsystem_derive(text, 1, depth=n)) for n in range(10)]
    assert lengths == [1, 2, 3, 5, 8, 13, 21, 34, 55, 89]


def test_parametric_derivation_matches_abop_figure_1_31():
    # ABOP §1.10.1, the parametric example and its published derivation.
    text = """
axiom: B(2)A(4,4)
A(x,y) : y <= 3 -> A(x*2, x+y)
A(x,y) : y > 3 -> B(x)A(x/y, 0)
B(x) : x < 1 -> C
B(x) : x >= 1 -> B(x-1)
"""
    expected = [
        "B(2)A(4,4)",
        "B(1)B(4)A(1,0)",
        "B(0)B(3)A(2,1)",
        "CB(2)A(4,3)",
        "CB(1)A(8,7)",
    ]
    for n, s in enumerate(expected):
        assert _core.lsystem_derive(text, 1, depth=n) == s
    last = _core.lsystem_derive(text, 1, depth=5)
    assert last.startswith("CB(0)B(8)A(")
    assert float(re.findall(r"A\(([^,]+),", last)[0]) == pytest.approx(8 / 7, rel=1e-15)


def test_context_sensitive_signal_propagation():
    # ABOP §1.8, eq. (1.6): b < a -> b, b -> a propagates the signal b rightwards.
    text = "axiom: baaaaaaaa\nb < a -> b\nb -> a\n"
    assert [_core.lsystem_derive(text, 1, depth=n) for n in (0, 1, 2, 8)] == [
        "baaaaaaaa",
        "abaaaaaaa",
        "aabaaaaaa",
        "aaaaaaaab",
    ]
    # In a bracketed string the context skips branches and ignored symbols.
    text = (
        "depth: 1\nignore: + F\naxiom: A(5) [ + F B ] F C\nA(x) < C -> X(x)\nA(x) < B -> Y(2*x)\n"
    )
    assert _core.lsystem_derive(text, 1) == "A(5)[+FY(10)]FX(5)"


def test_stochastic_alternatives_follow_their_probabilities():
    # 30000 independent choices in one step, and 2 x 1500 more over 20 steps.
    # Chi-square goodness of fit, 2 degrees of freedom, 0.1 % significance level.
    probabilities = np.array([0.2, 0.3, 0.5])
    text = f"depth: 1\naxiom: {'A' * 30000}\nA -> (0.2) a -> (0.3) b -> (0.5) c\n"
    counts = _core.lsystem_symbol_counts(text, seed=11)
    observed = np.array([counts.get(c, 0) for c in "abc"])
    assert observed.sum() == 30000
    expected = probabilities * 30000
    chi2 = float(((observed - expected) ** 2 / expected).sum())
    assert chi2 < CHI2_999[2], (observed, chi2)

    # A chain: each step one A chooses again; the choices of all steps are pooled.
    chain = f"depth: 20\naxiom: {'A' * 1500}\nA -> (0.2) aA -> (0.3) bA -> (0.5) cA\n"
    counts = _core.lsystem_symbol_counts(chain, seed=5)
    observed = np.array([counts.get(c, 0) for c in "abc"])
    assert observed.sum() == 20 * 1500
    expected = probabilities * observed.sum()
    chi2 = float(((observed - expected) ** 2 / expected).sum())
    assert chi2 < CHI2_999[2], (observed, chi2)


def test_rand_is_uniform():
    # 20000 draws of rand(2, 5) in 10 equal bins; chi-square, 9 d.o.f., 0.1 % level.
    text = f"depth: 1\naxiom: {'A' * 20000}\nA -> F(rand(2, 5))\n"
    s = _core.lsystem_derive(text, seed=3)
    values = np.array([float(v) for v in re.findall(r"F\(([^)]+)\)", s)])
    assert len(values) == 20000
    assert values.min() >= 2.0 and values.max() < 5.0
    observed, _ = np.histogram(values, bins=10, range=(2.0, 5.0))
    chi2 = float(((observed - 2000.0) ** 2 / 2000.0).sum())
    assert chi2 < CHI2_999[9], (observed, chi2)


def test_derivation_is_deterministic_per_seed():
    text = pp.plant.preset_text("paper")
    a = _core.lsystem_derive(text, 42)
    assert a == _core.lsystem_derive(text, 42)
    assert a != _core.lsystem_derive(text, 43)


def test_symbol_counts_come_in_the_same_order_in_every_process():
    # The counts were gathered in a Rust HashMap, whose iteration order is
    # seeded per process: the dict's keys came in another order on every run.
    text = pp.plant.preset_text("shrub")
    counts = _core.lsystem_symbol_counts(text, 1)
    assert len(counts) > 5
    assert list(counts) == sorted(counts)


@pytest.mark.parametrize(
    ("text", "line", "column", "words"),
    [
        ("axiom: F\nF -> F(1,\n", 2, 10, "expected a value"),
        ("axiom: F\n\nA(x) : x > 1 -> F(y)\n", 3, 19, "unknown name 'y'"),
        ("axiom: F[+F\n", 1, 9, "'[' without a matching ']'"),
        ("axiom: F]\n", 1, 9, "']' without a matching '['"),
        ("axiom: F\ndepht: 3\n", 2, 1, "unknown directive 'depht'"),
        ("axiom: F\nF -> (0.5) FF\n  -> (0.2) F\n", 2, 1, "sum to 0.7"),
        ("axiom: F\nF -> (0.5) FF\n  -> F\n", 3, 3, "needs a probability"),
        ("axiom: F\nF -> F % F\n", 2, 8, "'%' cannot name a module"),
        ("depth: 2\n", 2, 1, "no 'axiom:'"),
        ("axiom: F\n[ < A -> B\n", 2, 1, "a left context cannot be a bracket"),
        ("axiom: F\nA > ] -> B\n", 2, 5, "a right context cannot be a bracket"),
        ("axiom: F\nignore: + (\n", 2, 11, "'(' cannot be ignored"),
        ("axiom: F(foo(1))\n", 1, 10, "unknown function 'foo'"),
        ("angle: -3\naxiom: F\n", 1, 1, "angle must be >= 0"),
        # A second directive silently replaced the first (depth 3 here).
        ("depth: 2\naxiom: F\n  depth: 3\n", 3, 3, "a second 'depth' (the first is on line 1)"),
        ("axiom: F\naxiom: A\n", 2, 1, "a second 'axiom'"),
    ],
)
def test_parse_errors_name_line_and_column(text, line, column, words):
    with pytest.raises(pp.LSystemSyntaxError) as info:
        pp.Plant.from_lsystem(text)
    message = str(info.value)
    assert message.startswith(f"line {line}, column {column}: "), message
    assert words in message


def test_a_derivation_beyond_the_module_limit_stops():
    # F -> FF doubles: 2^20 modules after 20 steps, over a limit of 100000.
    text = "depth: 20\naxiom: F\nF -> FF\n"
    with pytest.raises(pp.LimitError, match=r"step 17 would exceed max_modules = 100000"):
        pp.Plant.from_lsystem(text, max_modules=100_000)
    with pytest.raises(pp.LimitError):
        pp.Plant.from_lsystem("max_modules: 1000\n" + text)
    # The default limit (5,000,000) stops an exponential grammar without exhausting memory.
    with pytest.raises(pp.LimitError, match="5000000"):
        pp.Plant.from_lsystem("depth: 60\naxiom: F\nF -> FF\n")
    # An override is bounded as the directive is (1e9): a larger one let the
    # string double until the allocation aborted the process, and one past
    # 2^64 raised an OverflowError from the core.
    doubling, refused = "depth: 60\naxiom: F\nF -> FF\n", r"^max_modules: must be a whole number in"
    for huge in (10**12, 2**70):
        with pytest.raises(pp.ParameterError, match=rf"{refused} \[1, 1000000000\]"):
            pp.Plant.from_lsystem(doubling, max_modules=huge)
        with pytest.raises(pp.ParameterError, match=rf"{refused} \[1, 1e9\]"):
            _core.PlantCore.from_lsystem(doubling, 1, min(huge, 2**64 - 1))


def test_non_finite_arguments_are_refused():
    with pytest.raises(pp.ParameterError, match=r"production at line 3 .* non-finite"):
        pp.Plant.from_lsystem("depth: 1\naxiom: A(0)\nA(x) -> F(1/x)\n")
    # The axiom is no production (it was named "the production at line 0").
    with pytest.raises(pp.ParameterError, match=r"the axiom \(line 2\) gives module 'F'"):
        pp.Plant.from_lsystem("angle: 30\naxiom: F(sqrt(-1))\n")


def test_ctrl_c_interrupts_a_long_derivation():
    import os
    import signal
    import threading

    # 100,000 modules rewritten 1000 times take about 4 s here (2e8 rewrites) in
    # constant memory, so the derivation cannot end before the SIGINT at 0.3 s.
    text = "depth: 1000\nmax_modules: 100000000\naxiom: " + "F" * 100_000 + "\nF -> F\n"
    # Python's own Ctrl-C handler, whatever the process inherited: a process
    # started in the background by a shell without job control ignores SIGINT,
    # and Python then installs no handler (this test failed so, 2026-12-16).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    import time

    start = time.perf_counter()
    try:
        with pytest.raises(KeyboardInterrupt):
            _core.lsystem_symbol_counts(text, seed=1)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.perf_counter() - start < 2.0


def _fenced_blocks(page: str) -> list[str]:
    """The contents of the fenced code blocks of a markdown page."""
    blocks, current = [], None
    for line in page.splitlines():
        if line.startswith("```"):
            if current is None:
                current = []
            else:
                blocks.append("\n".join(current) + "\n")
                current = None
        elif current is not None:
            current.append(line)
    return blocks


def test_the_example_grammar_of_the_docs_grows_a_leafy_tree():
    # docs/lsystem.md's example grammar must stay valid and do what it says.
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "lsystem.md").read_text()
    example = next(b for b in _fenced_blocks(page) if b.startswith("# A small tree."))
    plant = pp.Plant.from_lsystem(example, seed=1)
    # Apices shrink by 0.7 per step from l = 1 and turn into two leaves once l <= 0.1
    # (0.7^7 = 0.082): at depth 8 every surviving apex has become a leaf pair.
    assert len(plant) > 0 and len(plant) % 2 == 0
    # The documented default leaf, 0.12 x 0.06 m: a rhombus of half that product.
    assert np.allclose(plant.leaf_areas, 0.5 * 0.12 * 0.06)
    # The trunk: F(1) with radius 0.08 from the origin, growing up.
    assert plant.branch_lengths[0] == pytest.approx(1.0)
    assert plant.branch_base_radii[0] == pytest.approx(0.08)
    assert np.allclose(plant.branch_transforms[0, :3, 2], [0.0, 0.0, 1.0])


@pytest.mark.parametrize(
    ("text", "line", "column", "words"),
    [
        # More arguments than A's production takes: it never matched, silently.
        (
            "axiom: A(1, 2)\nA(x) -> F(x)\n",
            1,
            8,
            "module 'A' is given 2 arguments, but its "
            "productions take 1 (line 2): none would match it",
        ),
        # Fewer (none): the same.
        (
            "axiom: F A\nA(x) -> F(x)\n",
            1,
            10,
            "module 'A' is given 0 arguments, but its productions take 1 (line 2)",
        ),
        # More than the turtle reads: F's second argument was dropped, silently.
        (
            "axiom: F(1, 2)\n",
            1,
            8,
            "module 'F' is given 2 arguments, but the turtle reads at most 1",
        ),
        (
            "axiom: F L(0.1, 0.05, 3)\n",
            1,
            10,
            "module 'L' is given 3 arguments, but the turtle reads at most 2",
        ),
        (
            "axiom: F [(2) F]\n",
            1,
            10,
            "module '[' is given 1 argument, but the turtle reads at most 0",
        ),
        (
            "axiom: F\nF(l) -> F(l, 1)\n",
            2,
            9,
            "module 'F' is given 2 arguments, but its "
            "productions take 1 (line 2) and the turtle reads at most 1",
        ),
    ],
)
def test_modules_given_arguments_nothing_reads_are_refused(text, line, column, words):
    with pytest.raises(pp.LSystemSyntaxError) as info:
        pp.Plant.from_lsystem(text)
    message = str(info.value)
    assert message.startswith(f"line {line}, column {column}: "), message
    assert words in message, message


def test_modules_given_arguments_something_reads_are_taken():
    # A marker no production names, with any arguments; F without its
    # length (the step) beside a production for F(l); a module matched as a
    # context only; a production for A(x, y) that the turtle never sees.
    for text in (
        "axiom: B(1, 2, 3) F\n",
        "depth: 1\naxiom: F F(2)\nF(l) -> F(l * 2)\n",
        "depth: 1\naxiom: C(1) A\nC(x) < A -> F(x)\n",
        "depth: 2\naxiom: A(1, 2)\nA(x, y) -> F(x) A(y, x)\n",
    ):
        pp.Plant.from_lsystem(text)
    grown = pp.Plant.from_lsystem("depth: 1\naxiom: F F(2)\nF(l) -> F(l * 2)\n")
    assert grown.branch_lengths.tolist() == [1.0, 4.0]  # F alone is not rewritten
    # A production may still leave the turtle more than it reads: refused when drawn.
    with pytest.raises(pp.ParameterError, match=r"^grammar: module 0: 'F' has 2 arguments after"):
        pp.Plant.from_lsystem("depth: 1\naxiom: F(1, 2)\nF(a, b) -> F(a, b)\n")


@pytest.mark.parametrize("name", pp.presets())
def test_every_preset_grammar_passes_the_argument_checks(name):
    from polarplane.plant import preset_text

    grammar = preset_text(name)
    assert _core.lsystem_derive(grammar, 1, depth=0)  # parses
    assert len(pp.Plant.from_lsystem(grammar, seed=1)) > 0
