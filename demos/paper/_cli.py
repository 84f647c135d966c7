"""The shared command line of the paper-figure scripts (they differ only in the figure)."""

from soft_wetting.analysis.paper_figures import make_figure, parse_args
from soft_wetting.reporting import call_reporting_errors


def main(figure: str, doc: str, argv: list[str] | None = None) -> int:
    args = parse_args(figure, argv, doc)

    def run(args) -> int:
        res = make_figure(figure, args)
        print(f"wrote {res.png} and {res.csv}")
        if res.stick_slip_range is not None:
            print(f"stick-slip V̄ range: {res.stick_slip_range[0]:g} to "
                  f"{res.stick_slip_range[1]:g}")
        for note in res.notes:
            print(f"note: {note}")
        return 0

    return call_reporting_errors(run, args)
