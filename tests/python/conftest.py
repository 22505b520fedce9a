"""Reports how many comparisons the parity tests made."""


def pytest_terminal_summary(terminalreporter):
    from test_commonroad_parity import CHECKS

    terminalreporter.write_line(
        f"commonroad parity: {CHECKS['files']} files, {CHECKS['comparisons']} comparisons "
        "(point-bench vs commonroad-io)"
    )
