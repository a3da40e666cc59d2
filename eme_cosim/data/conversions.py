"""Factors from the non-SI units eme-cosim meets to SI: the one copy of each definition.

``value_si = value * FACTOR``. Every factor is the exact definition (international yard and
pound agreement of 1959, standard gravity of the CGPM 1901, the revolution as 2 pi rad), so
two modules converting the same unit give the same float. Used where English units or rpm
meet SI: the harness's unit table (``cosim.units``), the FMI ``UnitDefinitions``
(``data.variables``), the turbojet's pyCycle comparison (``engine.turbojet``) and the shaft's
rpm (``engine.components.shaft``).
"""

import math

#: avoirdupois pound [kg/lbm]
LBM_KG = 0.45359237
#: standard acceleration of gravity [m/s2]
G0_M_S2 = 9.80665
#: pound-force [N/lbf]: one lbm under standard gravity
LBF_N = LBM_KG * G0_M_S2
#: inch and foot [m]
INCH_M = 0.0254
FOOT_M = 0.3048
#: pound-force per square inch [Pa/psi]
PSI_PA = LBF_N / INCH_M ** 2
#: degree Rankine [K/degR] (a temperature difference and, from absolute zero, a temperature)
DEGR_K = 5.0 / 9.0
#: revolution per minute [(rad/s)/rpm]: one revolution is 2 pi rad, one minute 60 s
RPM_RAD_S = 2.0 * math.pi / 60.0
