"""One run of a comparison (Table 2 or a scenario set): its settings, status and metrics."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Case:
    """One run of the comparison."""

    region: int
    uncertainty: bool
    variant: str
    controller: str
    period: float
    half: bool = False                    # the convergence twin at period / 2
    files: list = field(default_factory=list)
    out: str = ''
    status: str = 'not run'
    exit_code: int | None = None
    reason: str = ''
    metrics: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    series: dict | None = None
    attempts: list = field(default_factory=list)    # statuses of timed-out attempts
    mean_speed: float | None = None       # turbulent set: V_hub of the turbulence [m/s]
    seed: int | None = None               # turbulent set: seed of the turbulence
    controller_cmd: str | None = None     # a user's controller: the command that starts it
    wind_measurement: str | None = None   # the control side's wind (None: the scenario's)
    column: str = ''                      # its name in the tables (default: controller)
    plot: dict | None = None              # a set's power curve points (1-s means)

    def __post_init__(self):
        if not self.column:
            self.column = self.controller

    @property
    def key(self) -> str:
        """Name of the case, unique within a comparison (its run directory)."""
        unc = 'with' if self.uncertainty else 'without'
        name = self.column.replace('/', '_')
        if self.mean_speed is not None:
            return f'v{self.mean_speed:g}_seed{self.seed}_{name}'
        return (f'region{self.region}_{unc}_uncertainty_{self.variant}_{name}'
                + ('_half_period' if self.half else ''))

    def label(self) -> str:
        """Return the case as a fixed-width label (progress lines and notes)."""
        if self.mean_speed is not None:
            return (f'{self.mean_speed:g} m/s seed {self.seed} region {self.region} '
                    f'{self.column:<5}')
        return (f'region {self.region} {self.column:<5} uncertainty '
                f'{"on " if self.uncertainty else "off"} {self.variant:<9}'
                + (f' period {self.period:g} s' if self.half else ''))
