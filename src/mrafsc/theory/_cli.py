"""The ``mrafsc certify`` subcommand: SPR / KYP / P11-range / error-bound certificate.

``mrafsc.cli`` calls :func:`add_parser` to register the subcommand and :func:`run` to
execute it. All the work is :func:`~mrafsc.theory.certificate.certify`; this module only
parses options, prints, and turns the library's bad-input errors (ValueError) into one stderr
line and exit code 2. It lives beside the certificate because it mirrors certify's signature
(the option of every parameter, for the error messages).
"""

from __future__ import annotations

import argparse
import json
import re
import sys

from .certificate import DEFAULT_EPS, DEFAULT_G_BOUND, certify
from .kyp import PAPER_P11

__all__ = ["add_parser", "run"]

# library parameter name -> command-line option, to point error messages at the option
_OPTION_OF = {
    "num": "--num",
    "den": "--den",
    "P11": "--P11",
    "eps": "--eps",
    "g_bound": "--g-bound",
    "mu": "--mu",
    "m": "--rules",
    "theta_max": "--theta-max",
    "Phi": "--Phi",
    "beta": "--beta",
    "sampling_rate": "--sampling-rate",
}


def add_parser(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``certify`` subparser to ``subparsers`` (an argparse ``_SubParsersAction``).

    The subparser's default ``func`` is :func:`run`.
    """
    p = subparsers.add_parser(
        "certify",
        help="check the reference model M = N/D (Eqs. 22-25, 34-37) and the error bound of Sec. 2.3",
        description=(
            "Certify a second-order reference model M(l) = N(l)/D(l) (coefficients highest power "
            "first): D Hurwitz, M strictly positive real by the frequency test and by the "
            "Kalman-Yakubovich lemma, P and Q for the chosen P11, the admissible P11 range "
            "(computed; the paper's printed 107.2 < P11 < 907.2 is an erratum) and the guaranteed "
            "tracking-error bound. Defaults are the paper's (Eq. 34, P11 = 400). "
            "Exit code: 0 when every verdict holds (Hurwitz, SPR by both tests, P > 0 and Q > 0, the bandwidth "
            "rule), 1 when some verdict does not, 2 for bad input."
        ),
    )
    p.add_argument(
        "--num",
        type=float,
        nargs="+",
        default=[1.0, 10.0],
        metavar="COEF",
        help="numerator N, highest power first (default: 1 10, i.e. l + 10)",
    )
    p.add_argument(
        "--den",
        type=float,
        nargs="+",
        default=[1.0, 40.0, 400.0],
        metavar="COEF",
        help="denominator D, highest power first, degree 2 (default: 1 40 400)",
    )
    p.add_argument(
        "--P11",
        type=float,
        default=PAPER_P11,
        help="free entry of P in P b = c (Eq. 36; default: 400, Eq. 37)",
    )
    p.add_argument(
        "--eps",
        type=float,
        default=DEFAULT_EPS,
        help="bound on the fuzzy approximation error, Eq. (18), units of u "
        f"(default: {DEFAULT_EPS:g}, not given in the paper)",
    )
    p.add_argument(
        "--g-bound",
        type=float,
        default=DEFAULT_G_BOUND,
        dest="g_bound",
        help="bound on |sum_j g_ij| (G = M(q)^-1), rad/s^2 per unit u "
        f"(default: {DEFAULT_G_BOUND:g}, normalized units)",
    )
    p.add_argument("--mu", type=float, default=0.02, help="e-modification rate (default: 0.02)")
    p.add_argument("--rules", type=int, default=27, help="number of fuzzy rules m (default: 27)")
    p.add_argument(
        "--theta-max",
        type=float,
        default=2.0,
        dest="theta_max",
        help="consequent bound theta_max (default: 2)",
    )
    p.add_argument("--Phi", type=float, default=0.1, help="boundary-layer width, rad/s (default: 0.1)")
    p.add_argument("--beta", type=float, default=None, help="beta of s = de/dt + beta e, rad/s (default: c1/c2 = 10)")
    p.add_argument(
        "--sampling-rate",
        type=float,
        default=200.0,
        dest="sampling_rate",
        help="sampling rate in Hz for the bandwidth rule beta <= f_s/5 (default: 200)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the text report")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``mrafsc certify`` with parsed ``args``; return the exit code.

    0: every verdict of the report holds (:attr:`~mrafsc.theory.certificate.CertifyReport.holds`);
    1: the model was analysed and some verdict does not hold (not Hurwitz, not SPR, P or Q not
    positive definite, a bandwidth rule violated); 2: malformed input, one line
    ``mrafsc certify: error: ...`` goes to stderr (unless ``args.debug`` is true, then the
    exception propagates).
    """
    try:
        report = certify(
            num=args.num,
            den=args.den,
            P11=args.P11,
            eps=args.eps,
            g_bound=args.g_bound,
            mu=args.mu,
            m=args.rules,
            theta_max=args.theta_max,
            Phi=args.Phi,
            beta=args.beta,
            sampling_rate=args.sampling_rate,
        )
    except ValueError as exc:  # InputError and InputTypeError are ValueErrors
        if getattr(args, "debug", False):  # mrafsc --debug: let the traceback through
            raise
        message = " ".join(str(exc).split())
        hit = re.match(r"The '(\w+)' parameter", message)
        if hit and hit.group(1) in _OPTION_OF:
            message += f" (option {_OPTION_OF[hit.group(1)]})"
        print(f"mrafsc certify: error: {message}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(report.to_dict(), allow_nan=False))
    else:
        print(report.to_text())
    return 0 if report.holds else 1
