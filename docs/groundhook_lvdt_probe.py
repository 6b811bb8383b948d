"""Run: python docs/groundhook_lvdt_probe.py (about 5 s). Why is the displacement ground hook so much worse on the real MR damper than on the 40 N-limited ideal damper?
One steady point each at the real damper's peak (nominal bridge, defaults 8 c2 / 0.5 c2, Fw = 230 N), each from
the previous frequency's state as a stepped sine from 2.90 Hz."""
import time
from twin.engine.jobs import FrfJob
from twin.engine.factory import make_controller
from twin.engine.simulation import TwinPlant
from twin.engine.measured import make_mr_plant, measured_point
from twin.engine.stepped_sine import steady_state_point
from twin.plant.dampers import IdealDamper
from twin.plant.sensors import SensorParameters

job = FrfJob(controller="groundhook_displacement", residual_force=2.0, damper="mr", df=0.02)
b, tmd, sh, st, crit = job.bridge_parameters, job.tmd, job.shaker, job.settings, job.criterion
fw, k1 = job.force_amplitude, b.modal_stiffness
freqs = [2.90, 2.92, 2.94, 2.96]

def sweep(name, plant, measured=False):
    t = time.perf_counter()
    for f in freqs:
        p, recs = steady_state_point(plant, f, fw, crit, k1)
        if measured:
            p = measured_point(p, recs, k1, sh.shaking_mass)
        print(f"{name:44s} {f:.2f} Hz  X1k1/Fw {p.amplitude_ratio:7.3f}  stroke {1e3*p.stroke_amplitude_m:6.1f} mm  "
              f"fpeak {p.damper_force_peak_n:5.1f} N  steady {p.steady}  dwell {p.dwell_s:.0f} s", flush=True)
    print(f"  ({time.perf_counter()-t:.0f} s)")

sweep("ideal, no limit", TwinPlant(b, tmd, sh, st, make_controller(job), IdealDamper(residual_force=2.0)))
sweep("ideal, 40 N", TwinPlant(b, tmd, sh, st, make_controller(job), IdealDamper(residual_force=2.0, force_limit=40.0)))
sweep("real MR damper, sensors", make_mr_plant(b, tmd, sh, st, make_controller(job)), True)
sweep("real MR damper, LVDT +-200 mm", make_mr_plant(b, tmd, sh, st, make_controller(job),
      sensor_parameters=SensorParameters(stroke_range=0.2)), True)
