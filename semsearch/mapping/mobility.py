"""How fast objects of each class move: the prior existence of a remembered object.

A map that outlives its mission remembers objects, and objects, unlike walls, move: the
television stays where it was, the laptop travels. Each class has a **mobility rate**
lambda [1/s], the rate at which an object of that class leaves the place where it was
seen (a Poisson model of being moved). A remembered object last seen ``dt`` seconds ago
is still where the map says with probability

    P(exists | dt) = exp(-lambda * dt),

its prior existence probability (:func:`existence_prior`). The agent uses it to decide
whether a remembered object that it does not see again is to be looked for later (it
probably is there: the line of sight was wrong) or written off for the mission (it
probably moved); see :class:`semsearch.agent.SearchAgent`.

The default rates (:data:`DEFAULT_MOBILITY_RATES`) are a table by judgement, not by
measurement: they are written as a mean time an object of the class stays in place, in
days, grouped as fixtures (plumbing, kitchen built-ins, doors: ten years), furniture and
large appliances (one year), household items that are moved now and then (a month),
items used daily (towels, clothes, remote controls: three days) and small carried
objects (phones, laptops, keys, food and dishes: half a day). Classes not in the table
get :data:`DEFAULT_RATE` (a month). Give your own with :class:`MobilityModel`.

Examples
--------
>>> m = MobilityModel.default()
>>> round(m.existence("Toilet", 86400.0), 4), round(m.existence("Laptop", 86400.0), 4)
(0.9997, 0.1353)
>>> MobilityModel.default(rates={"Laptop": 0.0}).existence("Laptop", 1e9)
1.0
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from semsearch._validation import _short

__all__ = [
    "DAY",
    "DEFAULT_MOBILITY_RATES",
    "DEFAULT_RATE",
    "MobilityModel",
    "existence_prior",
]

DAY = 86400.0
"""One day [s]."""


def _per(days: float) -> float:
    return 1.0 / (days * DAY)


_FIXTURE = _per(3650.0)
_FURNITURE = _per(365.0)
_MOVABLE = _per(30.0)
_DAILY = _per(3.0)
_CARRIED = _per(0.5)

_GROUPS: dict[float, tuple[str, ...]] = {
    _FIXTURE: (
        "Bathtub", "BathtubBasin", "CounterTop", "Dishwasher", "Door", "Faucet", "Fridge",
        "GarbageBag", "LightSwitch", "Microwave", "Mirror", "Oven", "Shower", "ShowerCurtain",
        "ShowerDoor", "ShowerGlass", "ShowerHead", "Sink", "SinkBasin", "StoveBurner", "StoveKnob",
        "Toilet", "ToiletPaperHanger", "TowelHolder", "HandTowelHolder", "Window", "ClothesDryer",
    ),
    _FURNITURE: (
        "ArmChair", "Bed", "Cabinet", "CoffeeMachine", "CoffeeTable", "Desk", "DeskLamp",
        "DiningTable", "Drawer", "Dresser", "FloorLamp", "HousePlant", "Painting", "Safe",
        "ShelvingUnit", "Shelf", "SideTable", "Sofa", "TVStand", "Television", "Toaster",
        "WashingMachine", "Ottoman", "Stool", "Chair", "Blinds", "Curtains",
    ),
    _MOVABLE: (
        "AlarmClock", "Box", "GarbageCan", "LaundryHamper", "Pillow", "Statue", "Vase",
        "Watch", "Desktop", "DogBed", "Cart", "VacuumCleaner", "WateringCan", "RoomDecor", "TeddyBear",
        "BasketBall", "BaseballBat", "TennisRacket", "Plunger", "ScrubBrush", "Candle", "TableTopDecor",
    ),
    _DAILY: (
        "Cloth", "DishSponge", "HandTowel", "RemoteControl", "SoapBar", "SoapBottle",
        "SprayBottle", "TissueBox", "ToiletPaper", "Towel", "Newspaper", "Book", "Boots",
        "Dumbbell", "Footstool", "Kettle", "Pan", "Pot", "PaperTowelRoll", "Bottle",
    ),
    _CARRIED: (
        "Apple", "Bowl", "Bread", "ButterKnife", "CD", "CellPhone", "CreditCard", "Cup",
        "Egg", "Fork", "KeyChain", "Knife", "Ladle", "Laptop", "Lettuce",
        "Mug", "Pen", "Pencil", "PepperShaker", "Plate", "Potato", "SaltShaker", "Spatula",
        "Spoon", "Tomato", "WineBottle", "AluminumFoil",
    ),
}

DEFAULT_MOBILITY_RATES: Mapping[str, float] = {
    cls: rate for rate, names in _GROUPS.items() for cls in names
}
"""Mobility rate per class [1/s] (ProcTHOR class names; module docstring)."""

DEFAULT_RATE: float = _MOVABLE
"""Rate [1/s] of a class missing from the table: a mean stay of a month."""


def _check_rate(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} must be a number [1/s], got {_short(value)}")
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name} must be a finite rate >= 0 [1/s], got {value!r}")
    return v


def existence_prior(rate: float, dt: float) -> float:
    """P(a remembered object is still in place) = exp(-rate * dt).

    Parameters
    ----------
    rate : float
        Mobility rate of its class [1/s], >= 0.
    dt : float
        Time since it was last seen [s]; negative values (clock skew) count as 0.

    Returns
    -------
    float
        In (0, 1]; 1 at ``dt <= 0`` or ``rate == 0``.

    Examples
    --------
    >>> existence_prior(1.0 / 86400.0, 86400.0) == math.exp(-1.0)
    True
    """
    r = _check_rate("rate", rate)
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(float(dt)):
        raise ValueError(f"dt must be a finite time [s], got {dt!r}")
    return math.exp(-r * max(0.0, float(dt)))


@dataclass(frozen=True, slots=True, kw_only=True)
class MobilityModel:
    """Per-class mobility rates [1/s] and the rate of any other class.

    Parameters
    ----------
    rates : mapping str -> float
        Rate per class name [1/s], each finite and >= 0 (0: never moves).
    default_rate : float
        Rate of a class not in ``rates`` [1/s].

    Examples
    --------
    >>> m = MobilityModel(rates={"Laptop": 1e-4}, default_rate=0.0)
    >>> m.rate("Laptop"), m.rate("Sofa")
    (0.0001, 0.0)
    """

    rates: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_MOBILITY_RATES))
    default_rate: float = DEFAULT_RATE

    def __post_init__(self) -> None:
        if not isinstance(self.rates, Mapping):
            raise TypeError(f"rates must be a mapping class name -> rate [1/s], got {_short(self.rates)}")
        clean: dict[str, float] = {}
        for k, v in self.rates.items():
            if not isinstance(k, str) or not k:
                raise TypeError(f"rates keys must be class names (non-empty str), got {k!r}")
            clean[k] = _check_rate(f"rates[{k!r}]", v)
        object.__setattr__(self, "rates", clean)
        object.__setattr__(self, "default_rate", _check_rate("default_rate", self.default_rate))

    @classmethod
    def default(cls, rates: Mapping[str, float] | None = None) -> MobilityModel:
        """The shipped table (:data:`DEFAULT_MOBILITY_RATES`), with ``rates`` overriding it."""
        table = dict(DEFAULT_MOBILITY_RATES)
        if rates is not None:
            if not isinstance(rates, Mapping):
                raise TypeError(f"rates must be a mapping class name -> rate [1/s], got {_short(rates)}")
            table.update(rates)
        return cls(rates=table)

    def rate(self, cls: str) -> float:
        """The mobility rate of class ``cls`` [1/s]."""
        return self.rates.get(cls, self.default_rate)

    def existence(self, cls: str, dt: float) -> float:
        """:func:`existence_prior` of an object of class ``cls`` last seen ``dt`` [s] ago."""
        return existence_prior(self.rate(cls), dt)
