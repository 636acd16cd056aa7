"""Parameter identification of the links from a measured record (excitation, least squares, record files).

A rig with a cart servo measures the cart position and the relative joint angles
(the URDF joint coordinates ``y = [x_c, phi_1, ..., phi_n]``) while it applies a
cart acceleration ``u``.  With the cart motion imposed, the link rows of the
equations of motion (relative coordinates, where the joint torques are the joint
friction only) read

    Y_links(q, v, a) pi = -d * v_links   (- c * tanh(v_links / v_eps) with the Coulomb friction),

with ``Y`` Pinocchio's joint-torque regressor (``pin.computeJointTorqueRegressor``,
``rnea(q, v, a) = Y pi``) and ``pi`` the inertial parameters of the links.

What the link rows can see
--------------------------
In a planar chain the mass of link ``k`` acts on the joints below it like a point
mass at the distal joint of link ``k - 1``, and on the lowest link's own joint not
at all; so the link rows depend on the masses only through the regrouped *base
parameters*, per link ``j`` (``M_j = m_{j+1} + ... + m_n`` the mass above it):

    h_j = m_j a_j + l_j M_j        first moment about joint j [kg m],
    I_j = J_j + m_j a_j^2 + l_j^2 M_j   inertia about joint j [kg m^2],
    d_j                            joint viscous friction [N m s/rad],
    c_j                            joint Coulomb friction [N m] (``friction="coulomb"``),

and the equations are homogeneous in them (no force or torque is measured).  The
record determines these ``3 n`` (``4 n``) numbers up to one common factor, and the link
accelerations of a model depend on nothing else.  The individual masses and the
common factor need ``n + 1`` values from elsewhere; the convention here
(:class:`IdentificationSettings`): the link **masses** ``m`` are given (weighed;
by default the robot's) and the **scale** is fixed by the centre-of-mass distance
``a`` of one link, ``anchor_link`` (balanced on an edge; by default the robot's value
of the top link).  Everything else (the other ``a``, every ``J`` and ``d``) is
identified, with confidence intervals.

Method
------
The default (``method="momentum"``, :mod:`~tripend_pin.identification.regressors`) writes the
link rows as Lagrange's equations, ``d/dt [P(q, v) pi] + E(q, v) pi + d v = 0`` (``P pi`` the
generalised momenta, ``E pi`` gravity minus ``dT/dq``), and convolves both sides with one
smooth kernel (``cos^4`` of half-width ``filter_width``, 0.2 s): the time derivative moves onto
the kernel, so the filtered equation holds exactly whatever the kernel, only first derivatives
of the measured angles are needed (Savitzky-Golay, ``velocity_window`` 0.05 s), and the kernel
can be as narrow in frequency as the encoder noise demands without biasing the estimate.
``method="acceleration"`` is the direct form: Pinocchio's joint-torque regressor on
Savitzky-Golay second derivatives (degree ``polyorder`` over ``window``), biased by the
filter's smoothing (kept for comparison).  Samples within the filters of the record ends are
dropped and the rest taken every ``stride`` samples.  The anchor's base parameter moves to the
right-hand side; the others follow from least squares with the link rows weighted by the
inverse residual spread of a first pass.  Their covariance is the Newey-West (sandwich) estimate
with the residuals correlated over the filters' support, propagated (linearised) to ``a, J, d``.

Friction model and refinement
-----------------------------
The joints' friction is viscous, or viscous plus Coulomb (``IdentificationSettings.friction``;
:func:`identify_record` chooses by held-out error).  On a clamped-cart record
:func:`identify_record` then refines the equation-error estimate by the simulation error over
short windows (:mod:`~tripend_pin.identification.refinement`) and keeps the refined model when
it predicts the held-out pieces better.

Record files
------------
CSV with a header ``t,u,x_c,phi_1,...,phi_n`` (s, m/s^2, m, rad; relative joint
angles), one sample a row, uniformly sampled (:func:`read_record`, :func:`write_record`).
"""

from .excitation import Excitation, ExcitationSettings, excitation
from .record_fit import RecordIdentification, identify_record
from .records import MIN_SAMPLES, Record, check_record, read_record, record_of, write_record
from .refinement import RefinementSettings, refine
from .settings import IdentificationSettings
from .solver import BaseFit, Identification, base_fit, fit_record, identification, identify
from .swings import free_swings
from .validation import HORIZONS, Validation, ValidationSettings, validate

__all__ = ["ExcitationSettings", "Excitation", "excitation", "IdentificationSettings", "Identification",
           "identify", "identification", "BaseFit", "base_fit", "fit_record", "Record", "read_record", "write_record",
           "record_of", "check_record", "MIN_SAMPLES", "free_swings",
           "validate", "Validation", "ValidationSettings", "HORIZONS", "identify_record", "RecordIdentification",
           "refine", "RefinementSettings"]
