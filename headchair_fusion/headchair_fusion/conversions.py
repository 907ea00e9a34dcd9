"""HeadAngles messages <-> fusion core values, and diagnostics."""
from __future__ import annotations

import math
from typing import Optional

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from headchair_common.stamps import seconds_to_stamp, stamp_to_seconds
from headchair_msgs.msg import HeadAngles

from headchair_fusion.core import FusedHead, HeadFusion, HeadSample


def head_sample(msg: HeadAngles) -> HeadSample:
    """A HeadAngles message as a core sample (angles rad, variances rad^2)."""
    return HeadSample(stamp_to_seconds(msg.header.stamp), msg.alpha, msg.beta, msg.gamma,
                      msg.alpha_variance, msg.beta_variance, msg.gamma_variance,
                      bool(msg.alpha_valid), bool(msg.beta_valid), bool(msg.gamma_valid))


def fused_msg(fused: FusedHead, frame_id: str, stamp: Optional[Time] = None) -> HeadAngles:
    """The fused head as HeadAngles (source fused); invalid angles are NaN with the flag false."""
    msg = HeadAngles()
    msg.header.stamp = stamp if stamp is not None else seconds_to_stamp(fused.stamp_s)
    msg.header.frame_id = frame_id
    msg.source = HeadAngles.SOURCE_FUSED
    for name, angle in (('alpha', fused.alpha), ('beta', fused.beta)):
        ok = bool(angle.valid and math.isfinite(angle.value))
        setattr(msg, name, float(angle.value) if ok else math.nan)
        setattr(msg, f'{name}_variance', float(angle.variance) if ok else math.inf)
        setattr(msg, f'{name}_valid', ok)
    g_ok = bool(fused.gamma_valid and math.isfinite(fused.gamma))
    msg.gamma = float(fused.gamma) if g_ok else math.nan
    msg.gamma_variance = float(fused.gamma_variance) if g_ok else math.inf
    msg.gamma_valid = g_ok
    return msg


def diagnostic_status(fusion: HeadFusion) -> DiagnosticStatus:
    """Counters of the fusion (rejected inputs, per-source use) as one DiagnosticStatus."""
    st = DiagnosticStatus()
    st.name, st.hardware_id = 'headchair_fusion: head pose', 'fusion_node'
    last = fusion.last
    if last is None:
        st.level, st.message = DiagnosticStatus.WARN, 'no head pose input yet'
    elif not last.beta.valid:
        st.level, st.message = DiagnosticStatus.ERROR, 'head yaw invalid: no usable source'
    elif fusion.nan_rejected or fusion.out_of_order or fusion.stale_rejected:
        st.level, st.message = DiagnosticStatus.WARN, 'rejected inputs (see counts)'
    else:
        st.level, st.message = DiagnosticStatus.OK, 'fusing ' + '+'.join(last.beta.used)
    values: dict[str, object] = {'nan_rejected': fusion.nan_rejected,
                                 'out_of_order_rejected': fusion.out_of_order,
                                 'stale_rejected': fusion.stale_rejected}
    for angle, filt in (('beta', fusion.beta), ('alpha', fusion.alpha)):
        for source, counts in filt.counts.items():
            for key, n in counts.items():
                values[f'{angle}.{source}.{key}'] = n
            std = math.degrees(math.sqrt(filt.source_variance(source)))
            values[f'{angle}.{source}.std_deg'] = f'{std:.3f}'
    if last is not None and last.beta.valid:
        values['beta_std_deg'] = f'{math.degrees(math.sqrt(last.beta.variance)):.3f}'
    st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    return st
