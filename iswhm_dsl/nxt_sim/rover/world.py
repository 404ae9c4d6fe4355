"""The simulated rover as one object: OSEK kernel + plant + software load, stepped together.

The plant steps in the kernel's 1 ms counter interrupt, so task bodies see it exactly as it is at
the instant they run. :meth:`RoverWorld.run` advances everything and samples a signal log every
``log_every_ms`` for traces and plots.
"""
from __future__ import annotations

from dataclasses import dataclass

from iswhm_dsl.nxt_sim.rover.faults import FaultSet
from iswhm_dsl.nxt_sim.osek.oil_config import OilConfig
from iswhm_dsl.nxt_sim.osek.kernel import Kernel
from iswhm_dsl.nxt_sim.rover.plant import Rock, Rover, RoverParams, SandPatch
from iswhm_dsl.nxt_sim.rover.software import Reasoner, Software, SoftwareConfig


@dataclass(frozen=True)
class Sample:
    t_ms: int
    x: float
    v: float
    motor_dps: tuple[float, float]
    axle_dps: tuple[float, float]
    current: tuple[float, float]
    battery_v: float
    sonar_cm: int
    touch: bool
    acc: tuple[float, float, float]
    duty: tuple[float, float]
    mode: str
    health: dict  # posteriors last published by the ISWHM task


class RoverWorld:
    def __init__(self, config: OilConfig, plant: Rover, software: Software, *,
                 tick_isr_us: float = 8.0, log_every_ms: int = 10, trace: bool = True,
                 bodies: dict | None = None):
        self.plant, self.software = plant, software
        self.log_every_ms = log_every_ms
        self.samples: list[Sample] = []
        all_bodies = software.bodies()
        all_bodies.update(bodies or {})
        self.kernel = Kernel(config, all_bodies, tick_isr_cycles=software.cost.cycles(tick_isr_us),
                             tick_hook=self._tick, trace=trace)

    @classmethod
    def build(cls, config: OilConfig, *, seed: int = 0, faults: FaultSet | None = None,
              params: RoverParams | None = None, rocks: tuple[Rock, ...] = (),
              sand: tuple[SandPatch, ...] = (), software_config: SoftwareConfig | None = None,
              reasoner: Reasoner | None = None, **kw) -> "RoverWorld":
        """Plant and software from their parts; the software's own noise seed follows ``seed``."""
        faults = faults or FaultSet()
        plant = Rover(params, seed=seed, faults=faults, rocks=rocks, sand=sand)
        if software_config is None:
            software_config = SoftwareConfig(seed=seed)
        sw = Software(plant, software_config, faults, reasoner)
        return cls(config, plant, sw, **kw)

    def _tick(self, kernel: Kernel) -> None:
        p = self.plant
        p.step()
        if p.t_ms % self.log_every_ms == 0:
            k = 57.29577951308232
            self.samples.append(Sample(
                p.t_ms, p.x, p.v, (p.omega[0] * k, p.omega[1] * k),
                (p.ground_speed[0] / p.p.axle_wheel * k, p.ground_speed[1] / p.p.axle_wheel * k),
                (p.current[0], p.current[1]), p.v_batt, p.sonar, p.touch,
                (p.acc_out[0], p.acc_out[1], p.acc_out[2]), (p.duty[0] * 100, p.duty[1] * 100),
                self.software.state.mode, self.software.state.health))

    def run(self, duration_ms: float) -> None:
        self.kernel.run(duration_ms * 1000)
