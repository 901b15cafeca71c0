"""Small builders for case files used by the xmlcase tests."""

from __future__ import annotations

from pathlib import Path

PARAMS = """
    <parameters>
      <parameter key="Visco" value="0.01" />
      <parameter key="TimeMax" value="1.0" />
      <parameter key="TimeOut" value="0.1" />
      {extra}
    </parameters>"""


def case_xml(
    commands: str,
    *,
    dp: float = 0.1,
    pmin: str = "-1 0 -1",
    pmax: str = "3 0 3",
    constants: str = "",
    params: str = "",
    casedef_extra: str = "",
    execution_extra: str = "",
    c0: float | None = None,
) -> str:
    """A complete case file around ``commands`` (2-D by default: pmin.y == pmax.y).

    ``c0`` sets the speed of sound (needed when a case has no fluid to derive it from).
    """
    speedsound = ('<speedsound value="0" auto="true" />' if c0 is None
                  else f'<speedsound value="{c0}" auto="false" />')
    x0, y0, z0 = pmin.split()
    x1, y1, z1 = pmax.split()
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<case>
  <casedef>
    <constantsdef>
      <gravity x="0" y="0" z="-9.81" />
      <rhop0 value="1000" />
      <hswl value="0" auto="true" />
      <gamma value="7" />
      <speedsystem value="0" auto="true" />
      <coefsound value="20" />
      {speedsound}
      <coefh value="1.0" />
      <cflnumber value="0.2" />
      {constants}
    </constantsdef>
    <mkconfig boundcount="240" fluidcount="9" />
    {casedef_extra}
    <geometry>
      <definition dp="{dp}">
        <pointmin x="{x0}" y="{y0}" z="{z0}" />
        <pointmax x="{x1}" y="{y1}" z="{z1}" />
      </definition>
      <commands><mainlist>
<setdrawmode mode="full" />
{commands}
      </mainlist></commands>
    </geometry>
  </casedef>
  <execution>{execution_extra}{PARAMS.format(extra=params)}
  </execution>
</case>
"""


def write_case(tmp: Path, commands: str, name: str = "T_Def.xml", **kw) -> Path:
    """Write :func:`case_xml` to ``tmp/name``."""
    path = tmp / name
    path.write_text(case_xml(commands, **kw), encoding="utf-8")
    return path


def box(point: str, size: str, fill: str = "solid") -> str:
    """A ``drawbox`` element."""
    px, py, pz = point.split()
    sx, sy, sz = size.split()
    return (f'<drawbox><boxfill>{fill}</boxfill><point x="{px}" y="{py}" z="{pz}" />'
            f'<size x="{sx}" y="{sy}" z="{sz}" /></drawbox>')
