"""Reference values of the turbojet benchmark from NASA pyCycle itself (same fuel and thermo).

``tests/engine/test_turbojet.py`` compares ``eme_cosim.engine.turbojet`` with the numbers this
script writes to ``benchmarks/turbojet_pycycle_reference.json`` (committed, with provenance).
The cycle is pyCycle's ``example_cycles/simple_turbojet.py`` (OpenMDAO/pyCycle 4.x), run with
CEA thermodynamics and JP-7 (``USE_TABULAR = False``), the fuel and property data our turbojet
uses; pyCycle's own benchmark test checks the TABULAR Jet-A variant instead, whose fuel alone
moves FAR and TSFC by ~1 %. Points: the design point (SLS, Fn 11800 lbf, T4 2370 degR,
compressor PR 13.5 eff 0.83, turbine eff 0.86, Nmech 8070 rpm, burner dP/P 0.03, CD nozzle
Cv 0.99), four SLS off-design points (Fn 11000, 10000, 9000, 8000 lbf) and pyCycle's
altitude point (5000 ft, Ma 0.2, Fn 8000 lbf).

Run (needs the ``maps`` extra: ``pip install om-pycycle``, and numpy < 2.3: pyCycle 4.4's CEA
fails under numpy 2.4 with "setting an array element with a sequence"; offline, ~2 min)::

    .venv/bin/python benchmarks/turbojet_pycycle.py [--out benchmarks/turbojet_pycycle_reference.json]
"""

import argparse
import datetime
import os
import pathlib
import platform

OFF_DESIGN = [  # (name, altitude [ft], Mach, Fn [lbf])
    ("OD_SLS_11000", 0.0, 0.000001, 11000.0),
    ("OD_SLS_10000", 0.0, 0.000001, 10000.0),
    ("OD_SLS_9000", 0.0, 0.000001, 9000.0),
    ("OD_SLS_8000", 0.0, 0.000001, 8000.0),
    ("OD_5000ft_M02_8000", 5000.0, 0.2, 8000.0),
]


def build(om, pyc):
    """The simple_turbojet cycle and its multipoint problem (pyCycle's example, CEA/JP-7)."""

    class Turbojet(pyc.Cycle):
        def setup(self):
            design = self.options["design"]
            self.options["thermo_method"] = "CEA"
            self.options["thermo_data"] = pyc.species_data.janaf
            fuel_type = "JP-7"
            self.add_subsystem("fc", pyc.FlightConditions())
            self.add_subsystem("inlet", pyc.Inlet())
            self.add_subsystem("comp", pyc.Compressor(map_data=pyc.AXI5, map_extrap=True),
                               promotes_inputs=["Nmech"])
            self.add_subsystem("burner", pyc.Combustor(fuel_type=fuel_type))
            self.add_subsystem("turb", pyc.Turbine(map_data=pyc.LPT2269),
                               promotes_inputs=["Nmech"])
            self.add_subsystem("nozz", pyc.Nozzle(nozzType="CD", lossCoef="Cv"))
            self.add_subsystem("shaft", pyc.Shaft(num_ports=2), promotes_inputs=["Nmech"])
            self.add_subsystem("perf", pyc.Performance(num_nozzles=1, num_burners=1))
            self.pyc_connect_flow("fc.Fl_O", "inlet.Fl_I", connect_w=False)
            self.pyc_connect_flow("inlet.Fl_O", "comp.Fl_I")
            self.pyc_connect_flow("comp.Fl_O", "burner.Fl_I")
            self.pyc_connect_flow("burner.Fl_O", "turb.Fl_I")
            self.pyc_connect_flow("turb.Fl_O", "nozz.Fl_I")
            self.connect("comp.trq", "shaft.trq_0")
            self.connect("turb.trq", "shaft.trq_1")
            self.connect("fc.Fl_O:stat:P", "nozz.Ps_exhaust")
            self.connect("inlet.Fl_O:tot:P", "perf.Pt2")
            self.connect("comp.Fl_O:tot:P", "perf.Pt3")
            self.connect("burner.Wfuel", "perf.Wfuel_0")
            self.connect("inlet.F_ram", "perf.ram_drag")
            self.connect("nozz.Fg", "perf.Fg_0")
            balance = self.add_subsystem("balance", om.BalanceComp())
            if design:
                balance.add_balance("W", units="lbm/s", eq_units="lbf", rhs_name="Fn_target")
                self.connect("balance.W", "inlet.Fl_I:stat:W")
                self.connect("perf.Fn", "balance.lhs:W")
                balance.add_balance("FAR", eq_units="degR", lower=1e-4, val=.017,
                                    rhs_name="T4_target")
                self.connect("balance.FAR", "burner.Fl_I:FAR")
                self.connect("burner.Fl_O:tot:T", "balance.lhs:FAR")
                balance.add_balance("turb_PR", val=1.5, lower=1.001, upper=8, eq_units="hp",
                                    rhs_val=0.)
                self.connect("balance.turb_PR", "turb.PR")
                self.connect("shaft.pwr_net", "balance.lhs:turb_PR")
            else:
                balance.add_balance("FAR", eq_units="lbf", lower=1e-4, val=.3,
                                    rhs_name="Fn_target")
                self.connect("balance.FAR", "burner.Fl_I:FAR")
                self.connect("perf.Fn", "balance.lhs:FAR")
                balance.add_balance("Nmech", val=1.5, units="rpm", lower=500., eq_units="hp",
                                    rhs_val=0.)
                self.connect("balance.Nmech", "Nmech")
                self.connect("shaft.pwr_net", "balance.lhs:Nmech")
                balance.add_balance("W", val=168.0, units="lbm/s", eq_units="inch**2")
                self.connect("balance.W", "inlet.Fl_I:stat:W")
                self.connect("nozz.Throat:stat:area", "balance.lhs:W")
            newton = self.nonlinear_solver = om.NewtonSolver()
            newton.options["atol"] = 1e-10
            newton.options["rtol"] = 1e-10
            newton.options["iprint"] = -1
            newton.options["maxiter"] = 50
            newton.options["solve_subsystems"] = True
            newton.options["max_sub_solves"] = 100
            newton.options["reraise_child_analysiserror"] = False
            newton.linesearch = om.BoundsEnforceLS()
            newton.linesearch.options["bound_enforcement"] = "scalar"
            newton.linesearch.options["iprint"] = -1
            self.linear_solver = om.DirectSolver()
            super().setup()

    class MPTurbojet(pyc.MPCycle):
        def setup(self):
            self.pyc_add_pnt("DESIGN", Turbojet())
            self.set_input_defaults("DESIGN.Nmech", 8070.0, units="rpm")
            self.set_input_defaults("DESIGN.inlet.MN", 0.60)
            self.set_input_defaults("DESIGN.comp.MN", 0.020)
            self.set_input_defaults("DESIGN.burner.MN", 0.020)
            self.set_input_defaults("DESIGN.turb.MN", 0.4)
            self.pyc_add_cycle_param("burner.dPqP", 0.03)
            self.pyc_add_cycle_param("nozz.Cv", 0.99)
            for name, alt, mach, fn in OFF_DESIGN:
                self.pyc_add_pnt(name, Turbojet(design=False))
                self.set_input_defaults(name + ".fc.MN", val=mach)
                self.set_input_defaults(name + ".fc.alt", alt, units="ft")
                self.set_input_defaults(name + ".balance.Fn_target", fn, units="lbf")
            self.pyc_use_default_des_od_conns()
            self.pyc_connect_des_od("nozz.Throat:stat:area", "balance.rhs:W")
            super().setup()

    prob = om.Problem()
    prob.model = MPTurbojet()
    prob.setup(check=False)
    prob.set_val("DESIGN.fc.alt", 0, units="ft")
    prob.set_val("DESIGN.fc.MN", 0.000001)
    prob.set_val("DESIGN.balance.Fn_target", 11800.0, units="lbf")
    prob.set_val("DESIGN.balance.T4_target", 2370.0, units="degR")
    prob.set_val("DESIGN.comp.PR", 13.5)
    prob.set_val("DESIGN.comp.eff", 0.83)
    prob.set_val("DESIGN.turb.eff", 0.86)
    # pyCycle's example initial guesses
    prob["DESIGN.balance.FAR"] = 0.0175506829934
    prob["DESIGN.balance.W"] = 168.453135137
    prob["DESIGN.balance.turb_PR"] = 4.46138725662
    prob["DESIGN.fc.balance.Pt"] = 14.6955113159
    prob["DESIGN.fc.balance.Tt"] = 518.665288153
    for name, alt, mach, fn in OFF_DESIGN:
        prob[name + ".balance.W"] = 166.073
        prob[name + ".balance.FAR"] = 0.01680
        prob[name + ".balance.Nmech"] = 8197.38
        prob[name + ".fc.balance.Pt"] = 15.703
        prob[name + ".fc.balance.Tt"] = 558.31
        prob[name + ".turb.PR"] = 4.6690
    return prob


def point_values(prob, name):
    """The compared quantities of point *name* (pyCycle's English units)."""
    def val(path, units=None):
        return float(prob.get_val(f"{name}.{path}", units=units)[0])
    return {"W_lbm_s": val("inlet.Fl_O:stat:W", "lbm/s"), "FAR": val("balance.FAR"),
            "PR_turbine": val("turb.PR"), "OPR": val("perf.OPR"),
            "TSFC_lbm_lbf_h": val("perf.TSFC", "lbm/(h*lbf)"),
            "Tt3_degR": val("comp.Fl_O:tot:T", "degR"), "Tt4_degR": val("burner.Fl_O:tot:T", "degR"),
            "N_rpm": val("Nmech", "rpm"), "Fn_lbf": val("perf.Fn", "lbf"),
            "Fg_lbf": val("nozz.Fg", "lbf"), "ram_drag_lbf": val("inlet.F_ram", "lbf"),
            "Ts0_degR": val("fc.Fl_O:stat:T", "degR"), "Ps0_psia": val("fc.Fl_O:stat:P", "psi"),
            "SMN_pct": val("comp.SMN"), "SMW_pct": val("comp.SMW"),
            # convergence of the point: the shaft balance, and (off-design) the thrust target
            # and the throat area against the design's
            "residual_shaft_hp": val("shaft.pwr_net", "hp")}


def check_converged(prob, points):
    """Raise unless every point met its balances (the solver does not raise on its own)."""
    a_des = float(prob.get_val("DESIGN.nozz.Throat:stat:area", units="inch**2")[0])
    for name, pt in points.items():
        target = pt.get("Fn_target_lbf", 11800.0)
        problems = []
        if abs(pt["Fn_lbf"] - target) > 1e-7 * target:
            problems.append(f"Fn {pt['Fn_lbf']!r} lbf vs {target!r}")
        if abs(pt["residual_shaft_hp"]) > 1e-6:
            problems.append(f"shaft residual {pt['residual_shaft_hp']!r} hp")
        if name != "DESIGN":
            area = float(prob.get_val(f"{name}.nozz.Throat:stat:area", units="inch**2")[0])
            pt["throat_area_rel_error"] = area / a_des - 1.0
            if abs(area / a_des - 1.0) > 1e-7:
                problems.append(f"throat area {area!r} in2 vs design {a_des!r}")
        if problems:
            raise RuntimeError(f"pyCycle point {name} did not converge: {'; '.join(problems)}")


def main():
    """Run pyCycle and write the reference JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(pathlib.Path(__file__).with_name(
        "turbojet_pycycle_reference.json")))
    args = parser.parse_args()
    # no OpenMDAO report folders in the working directory
    os.environ.setdefault("OPENMDAO_REPORTS", "0")
    import numpy
    import openmdao
    import openmdao.api as om
    import pycycle
    import pycycle.api as pyc

    from eme_cosim.data.atomic import write_json

    prob = build(om, pyc)
    prob.set_solver_print(level=-1)
    prob.run_model()
    points = {"DESIGN": {"alt_ft": 0.0, "MN": 0.000001, **point_values(prob, "DESIGN")}}
    for name, alt, mach, fn in OFF_DESIGN:
        points[name] = {"alt_ft": alt, "MN": mach, "Fn_target_lbf": fn,
                        **point_values(prob, name)}
    check_converged(prob, points)
    doc = {"description": "pyCycle simple_turbojet with CEA thermo and JP-7 (the fuel and "
                          "property data of eme_cosim.engine.turbojet); written by "
                          "benchmarks/turbojet_pycycle.py",
           "provenance": {"pycycle": pycycle.__version__, "openmdao": openmdao.__version__,
                          "numpy": numpy.__version__, "python": platform.python_version(),
                          "thermo_method": "CEA", "thermo_data": "pycycle.species_data.janaf",
                          "fuel_type": "JP-7", "newton_tol": 1e-10,
                          "date": datetime.date.today().isoformat()},
           "points": points}
    write_json(args.out, doc, indent=1)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
