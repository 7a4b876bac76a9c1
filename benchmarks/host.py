"""The machine a benchmark ran on, for its printed header: ratios between kernels differ
between processors (docs/performance.md, "Step cost")."""

from __future__ import annotations

from pathlib import Path


def cpu_name() -> str:
    """The processor's model name, family and model (Linux), else what `platform` knows."""
    try:
        first_cpu = Path("/proc/cpuinfo").read_text().split("\n\n")[0]
        fields = {k.strip(): v.strip() for k, v in (line.split(":", 1) for line in first_cpu.splitlines() if ":" in line)}
        return f"{fields['model name']} (family {fields['cpu family']}, model {fields['model']})"
    except (OSError, KeyError):
        import platform

        return platform.processor() or "an unknown processor"
