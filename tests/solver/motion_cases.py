"""Small case files with a ``<motion>`` block for the motion tests (written here, not copied)."""

from __future__ import annotations

from pathlib import Path

MOVING_SQUARE = """<?xml version="1.0" encoding="UTF-8" ?>
<case>
  <casedef>
    <constantsdef>
      <gravity x="0" y="0" z="-9.81" />
      <rhop0 value="1000" />
      <hswl value="0" auto="true" />
      <gamma value="7" />
      <speedsystem value="0" auto="true" />
      <coefsound value="20" />
      <speedsound value="0" auto="true" />
      <coefh value="1.0" />
      <cflnumber value="0.2" />
    </constantsdef>
    <mkconfig boundcount="240" fluidcount="9" />
    <geometry>
      <definition dp="{dp}">
        <pointmin x="-0.1" y="0" z="-0.1" />
        <pointmax x="1.1" y="0" z="0.8" />
      </definition>
      <commands>
        <mainlist>
          <setdrawmode mode="full" />
          <setmkfluid mk="0" />
          <drawbox>
            <boxfill>solid</boxfill>
            <point x="0" y="-1" z="0" />
            <size x="1.0" y="2" z="0.3" />
          </drawbox>
          <setmkbound mk="0" />
          <drawbox>
            <boxfill>bottom | left | right</boxfill>
            <point x="{w0}" y="-1" z="{w0}" />
            <size x="{wsize}" y="2" z="0.7" />
          </drawbox>
          <setmkvoid />
          <drawbox>
            <boxfill>solid</boxfill>
            <point x="0.3" y="-1" z="0.15" />
            <size x="0.2" y="2" z="0.2" />
          </drawbox>
          <setmkbound mk="1" />
          <drawbox>
            <boxfill>solid</boxfill>
            <point x="0.3" y="-1" z="0.15" />
            <size x="0.2" y="2" z="0.2" />
          </drawbox>
        </mainlist>
      </commands>
    </geometry>
    <motion>
{motion}
    </motion>
  </casedef>
  <execution>
    <parameters>
      <parameter key="StepAlgorithm" value="{step}" />
      <parameter key="VerletSteps" value="40" />
      <parameter key="Kernel" value="2" />
      <parameter key="ViscoTreatment" value="1" />
      <parameter key="Visco" value="0.01" />
      <parameter key="ViscoBoundFactor" value="1" />
      <parameter key="DensityDT" value="2" />
      <parameter key="DensityDTvalue" value="0.1" />
      <parameter key="TimeMax" value="{tmax}" />
      <parameter key="TimeOut" value="{tout}" />
    </parameters>
  </execution>
</case>
"""

#: the square moves right at 0.5 m/s for 0.2 s, then back (a cycle), from t = 0.02 s
SQUARE_MOTION = """      <objreal ref="1">
        <begin mov="1" start="0.02" />
        <mvrect id="1" duration="0.2" next="2"><vel x="0.5" y="0" z="0" /></mvrect>
        <mvrect id="2" duration="0.2" next="1"><vel x="-0.5" y="0" z="0" /></mvrect>
      </objreal>"""


def write_square(folder: Path, motion: str = SQUARE_MOTION, *, dp: float = 0.02,
                 step: int = 2, tmax: float = 0.1, tout: float = 0.02) -> Path:
    """Write the moving-square case into ``folder``; return the ``_Def.xml`` path."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "MovingSquare_Def.xml"
    w0 = -2 * dp
    path.write_text(MOVING_SQUARE.format(dp=dp, motion=motion, step=step, tmax=tmax, tout=tout,
                                         w0=w0, wsize=1.0 + 4 * dp))
    return path
