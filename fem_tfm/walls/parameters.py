"""Particle–wall collision parameters, validated once at construction."""
from dataclasses import dataclass

from ..errors import InputError, check_range

#: inertia parameter q = 4I/(m d^2) of a homogeneous sphere (paper, below Eq. 5)
Q_HOMOGENEOUS_SPHERE = 0.4
OMEGA_BAR_CHOICES = ("correlation", "zero")


@dataclass(frozen=True)
class WallParameters:
    """Coefficients of a particle–wall collision (paper Eqs. 4–7) and model options.

    mu: Coulomb friction (>= 0); e: normal restitution in (0, 1]; beta: tangential restitution of the
    contact point in [-1, 1]; ep: particle–particle normal restitution of the Jenkins–Louge factor
    (2 - e ep)/(2 + e ep) in D, Q, Q_t, Q_r (None: factor 1); omega_bar: mean spin at the wall,
    'correlation' (paper's DPM fit, V_t = (1 - mu/2) u_t) or 'zero' (V_t = u_t); q: 4I/(m d^2).
    Comparison models also use: phi (specularity, JJ), eps_max (packing of the JJ prefactor),
    wall_friction (tan delta_w of Johnson & Jackson's frictional wall stress N_f tan delta_w).
    Only the ranges every model shares are checked here; a model checks what it alone needs
    (``check_spin_correlation`` for the models with the paper's spin correlation).
    """

    mu: float = 0.3
    e: float = 0.9
    beta: float = 0.3
    ep: float | None = None
    omega_bar: str = "correlation"
    q: float = Q_HOMOGENEOUS_SPHERE
    phi: float = 0.1
    eps_max: float = 0.64356
    wall_friction: float = 0.0

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        set_("mu", check_range("mu", self.mu, lo=0.0))
        set_("e", check_range("e", self.e, lo=0.0, hi=1.0, lo_open=True))
        set_("beta", check_range("beta", self.beta, lo=-1.0, hi=1.0))
        if self.ep is not None:
            set_("ep", check_range("ep", self.ep, lo=0.0, hi=1.0, lo_open=True))
        if self.omega_bar not in OMEGA_BAR_CHOICES:
            raise InputError("omega_bar", self.omega_bar, "one of " + ", ".join(OMEGA_BAR_CHOICES))
        set_("q", check_range("q", self.q, lo=0.0, hi=2.0 / 3.0, lo_open=True))
        set_("phi", check_range("phi", self.phi, lo=0.0, hi=1.0))
        set_("eps_max", check_range("eps_max", self.eps_max, lo=0.0, hi=1.0, lo_open=True, hi_open=True))
        set_("wall_friction", check_range("wall_friction", self.wall_friction, lo=0.0))

    @property
    def ep_factor(self):
        """Jenkins–Louge correction (2 - e e_p)/(2 + e e_p) of paper Eq. 30 (1 without e_p)."""
        return 1.0 if self.ep is None else (2.0 - self.e * self.ep) / (2.0 + self.e * self.ep)

    @property
    def mu0(self):
        """|mu_0| = |cot theta_c| = q/(1+q) (1+beta)/(mu (1+e)), paper Eq. 6 (inf for mu = 0)."""
        num = self.q / (1.0 + self.q) * (1.0 + self.beta)
        return num / (self.mu * (1.0 + self.e)) if self.mu > 0 else (float("inf") if num > 0 else 0.0)

    @property
    def mu_mu0(self):
        """mu |mu_0| = q/(1+q) (1+beta)/(1+e): finite for every mu, the prefactor of S, D and Q."""
        return self.q / (1.0 + self.q) * (1.0 + self.beta) / (1.0 + self.e)

    def check_spin_correlation(self, model="the paper's spin correlation"):
        """mu < 2 where omega_bar = 'correlation': V_t = (1 - mu/2) u_t keeps the sense of the slip."""
        if self.omega_bar == "correlation" and self.mu >= 2.0:
            raise InputError("mu", self.mu, f"[0, 2) for {model} with omega_bar = 'correlation' "
                             "(V_t = (1 - mu/2) u_t); any mu >= 0 with omega_bar = 'zero'")

    @property
    def contact_slip_factor(self):
        """V_t/u_t: 1 - mu/2 from the paper's spin correlation omega_bar = -(mu/d) u x n, or 1."""
        self.check_spin_correlation()
        return 1.0 - 0.5 * self.mu if self.omega_bar == "correlation" else 1.0


def check_lambda(lam):
    """lambda = 5 Theta_r/(2 Theta_t) >= 0 (paper, below Eq. 15)."""
    return check_range("lam", lam, lo=0.0)
