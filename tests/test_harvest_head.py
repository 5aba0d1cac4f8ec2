"""The harvester head's work from the stem: the taper's volume against the volume
function, bucking conserving the stem's volume, processing time proportional to the fed
length over the feed speed, the saw's cut time within its chip and power bounds, the fall
of a uniform rod against its closed-form integral, and the chassis' drive energy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from cosim.control.delimbing import Branches, refeed
from cosim.control.felling import G, Saw, fall_time
from cosim.control.harvest import ELEMENT_ORDER
from cosim.control.head import KEYS, OWN_KEYS, HarvesterHead
from cosim.control.processing import FeedRollers, process_stem
from cosim.errors import ModelError
from cosim.mechanics.chassis import Chassis, Pose
from cosim.mechanics.traction import drive_energy
from cosim.schema.harvest import HEAD
from cosim.sensing.bucking import DEFAULT_RULE, Log, buck
from cosim.sensing.stand import Tree
from cosim.sensing.standgen import StandSpec, generate_stand
from cosim.sensing.taper import Taper
from cosim.sensing.volume import stem_volume

DENSITY = 850.0


@pytest.fixture(scope="module")
def stems() -> list[Tree]:
    """The marked stems of two generated pine stands, small and large mean diameter."""
    return [t for dbh in (0.16, 0.28) for t in generate_stand(
        StandSpec(length=30.0, dbh_mean=dbh, seed=3)).marked()]


def test_taper_matches_dbh_and_the_volume_function(stems) -> None:
    """The fitted taper passes through the dbh at 1.3 m, integrates (numerically, apart
    from its closed form) to Laasasenaho's stem volume, and narrows upwards."""
    for t in stems[:20]:
        tp = Taper.of(t)
        assert tp.diameter(1.3) == pytest.approx(t.dbh, rel=1e-12)
        v_num = quad(lambda h, tp=tp: math.pi / 4 * tp.diameter(h) ** 2, tp.stump, t.height)[0]
        assert v_num == pytest.approx(stem_volume(t.dbh, t.height, "pine"), rel=1e-6)
        h = np.linspace(tp.stump, t.height, 50)
        assert np.all(np.diff([tp.diameter(x) for x in h]) < 0)


def test_bucking_conserves_volume_and_keeps_the_rule(stems) -> None:
    """Logs plus top add up to the stem (within 1 %, here to rounding), lie end to end
    from the stump to the top, have allowed lengths and at least their assortment's top
    diameter; sawlogs come before pulpwood along the stem."""
    rule = {a.name: a for a in DEFAULT_RULE}
    total_stand = total_logs = 0.0
    for t in stems:
        tp = Taper.of(t)
        logs, top = buck(tp)
        total_stand += t.volume()
        total_logs += sum(lg.volume for lg in logs) + top.volume
        z = tp.stump
        for lg in [*logs, top]:
            assert lg.z0 == pytest.approx(z)
            z += lg.length
        assert z == pytest.approx(t.height)
        for lg in logs:
            a = rule[lg.assortment]
            assert min(abs(lg.length - L) for L in a.lengths) < 1e-12
            assert lg.top_diameter >= a.min_top
        kinds = [lg.assortment for lg in logs]
        assert kinds == sorted(kinds, key=lambda k: list(rule).index(k))
    assert total_logs == pytest.approx(total_stand, rel=0.01)
    assert total_logs == pytest.approx(total_stand, rel=1e-9)


def test_processing_time_is_fed_length_over_feed_speed(stems) -> None:
    """Rollers whose power and acceleration never limit feed each stem in its fed length
    over the feed speed (within 1 %). The default head's whole processing time (feeding,
    cross-cuts and the re-feeds of whorls that stalled it) over stems of 1 to 4 logs is
    within 10 % on average of one constant times the fed length over the feed speed, the
    speed being the rollers' through the stem, ``int ds / min(v0, P / (k d(s)))`` along the
    logs (measured: 3.8 %, the largest 21 %); against the no-load speed ``L / v0`` it is 11 %
    (thick butts feed at their power's speed)."""
    for v in (5.0, 10.0):
        ideal = HarvesterHead(feed=FeedRollers(speed=v, power=1e12, acc=1e9, force=1e12))
        for s in stems:
            p = ideal.work(s, DENSITY)[1]
            assert sum(p.t_feed) == pytest.approx(p.fed_length / v, rel=0.01)
    head = HarvesterHead()
    work = [(head.taper(t), head.work(t, DENSITY)[1]) for t in stems]
    work = [(tp, p) for tp, p in work if p.logs]
    x = np.array([sum(_fed_over_speed(tp, lg, head.feed) for lg in p.logs) for tp, p in work])
    t = np.array([p.duration for _, p in work])
    k = float(x @ t / (x @ x))
    assert float(np.mean(np.abs(t / (k * x) - 1.0))) < 0.10
    assert np.corrcoef(x, t)[0, 1] > 0.98
    assert len({len(p.logs) for _, p in work}) >= 3
    assert sum(p.refeeds for _, p in work) > 0         # the re-feeds are in the times


def _fed_over_speed(taper: Taper, lg: Log, feed: FeedRollers) -> float:
    """The log's length over the rollers' speed through it, ``int ds / v(s)`` (s), by the
    trapezoid rule on 200 intervals."""
    z = np.linspace(lg.z0, lg.z0 + lg.length, 201)
    return float(np.trapezoid([1.0 / feed.speed_at(taper.diameter(float(h))) for h in z], z))


def _feed_time_by_speed(L: float, m: float, F: float, f: FeedRollers) -> float:
    """Time (s) to feed ``L`` (m) from a stop to a stop against a constant resistance
    ``F`` (N) with ``m`` (kg) moving, integrated over the speed (not along the stem):
    speeding up at a(u) = min(a_max, (min(F_max, P / u) - F) / m) with ds = u du / a,
    dt = du / a, braking at min(a_max, (F_max + F) / m), cruising at v0 if it gets there."""
    a = lambda u: min(f.acc, (min(f.force, f.power / max(u, 1e-12)) - F) / m)  # noqa: E731
    ab = min(f.acc, (f.force + F) / m)
    top = min(f.speed, f.power / F)
    kink = [f.power / f.force] if f.power / f.force < top else None

    def s_up(v: float) -> float:
        return quad(lambda u: u / a(u), 0.0, v, points=kink if kink and kink[0] < v else None,
                    limit=200)[0]

    def t_up(v: float) -> float:
        return quad(lambda u: 1.0 / a(u), 0.0, v,
                    points=kink if kink and kink[0] < v else None, limit=200)[0]

    if f.speed < f.power / F and s_up(top) + top**2 / (2 * ab) <= L:
        return t_up(top) + (L - s_up(top) - top**2 / (2 * ab)) / top + top / ab
    v = brentq(lambda v: s_up(v) + v * v / (2 * ab) - L, 1e-9, top * (1 - 1e-12))
    return t_up(v) + v / ab


def test_a_heavy_stem_feeds_by_its_equation_of_motion() -> None:
    """A log of a cylindrical stem (constant resistance k d) fed from a stop to a stop: the
    march along the log agrees within 0.5 % with the equation of motion integrated over the
    speed (pull-, power- and acceleration-limited speed-up, braking with the knives'
    help); the heavy stem is limited by its mass and the power (it never reaches v0), the
    light one by the rollers' acceleration and v0."""
    for d, L, power, heavy in ((0.375, 5.0, 40e3, True), (0.45, 5.5, 60e3, True),
                               (0.12, 4.0, 40e3, False)):
        tp = Taper(d, 30.0 if heavy else 12.0, 0.0)          # p = 0: a cylinder
        f = FeedRollers(power=power)
        lg = Log("sawlog", tp.stump, L, d, d, tp.volume(tp.stump, tp.stump + L))
        p = process_stem(tp, [lg], lg, f, Saw(), DENSITY)
        m = DENSITY * tp.volume(tp.stump, tp.height)
        want = _feed_time_by_speed(L, m, f.resistance(d), f)
        assert p.t_feed[0] == pytest.approx(want, rel=5e-3)
        v0_time = L / f.speed + f.speed / f.acc                # the light stem's trapezoid
        assert (p.t_feed[0] > 1.5 * v0_time) == heavy


def test_feed_energy_is_the_delimbing_work_plus_the_starts() -> None:
    """Feed energy = (k d L + the kinetic energy at each log's top speed + the whorls'
    breaking work F_w d_b) / efficiency, computed here by hand, for a stem whose logs all
    reach v0 (ample power, 20 m/s^2) and whose whorls the rollers pull through."""
    t = Tree("c", 0, 0, 0.2, 17.0, species="pine")
    f = FeedRollers(power=1e12, acc=20.0)
    bare = HarvesterHead(feed=f, branches=Branches(strength=1e-9))
    tp = bare.taper(t)
    _, p = bare.work(t, DENSITY)
    work = sum(quad(lambda h: f.delimb * tp.diameter(h), lg.z0, lg.z0 + lg.length)[0]
               for lg in p.logs)
    kinetic = sum(0.5 * DENSITY * tp.volume(lg.z0, t.height) * f.speed**2 for lg in p.logs)
    assert p.energy_feed == pytest.approx((work + kinetic) / f.efficiency, rel=1e-3)
    branchy = HarvesterHead(feed=f)
    _, pb = branchy.work(t, DENSITY)
    b = branchy.branches
    fed = [h for h in b.whorls(tp) if any(lg.z0 <= h < lg.z0 + lg.length for lg in p.logs)]
    breaking = sum(b.force(tp.diameter(h)) * b.branch_diameter(tp.diameter(h)) for h in fed)
    assert len(fed) > 5 and pb.refeeds == 0
    assert pb.energy_feed - p.energy_feed == pytest.approx(breaking / f.efficiency, rel=1e-9)


def test_a_refeed_by_hand() -> None:
    """A whorl that the first arrival left 5 kJ short of breaking, on 500 kg feeding at
    3 m/s with 10 kN of pull to spare (a_up 8 m/s^2), 40 mm branches, re-fed from 0.5 m
    back: each run-up hits at min(3, sqrt(2 8 0.5)) = 2.83 m/s and gives 500 8 / 2 + 10e3
    0.04 = 2400 J, so 3 re-feeds; each the way back 2 sqrt(0.5 / 8) = 0.5 s (peak 2 m/s)
    and the run-up sqrt(2 0.5 / 8) = 0.354 s: 2.56 s; the ways back 3 x 500 2^2 / 2 =
    3 kJ."""
    n, t, e = refeed(5000.0, 500.0, 10e3, 0.04, 3.0, 8.0, 0.5)
    assert n == 3
    assert t == pytest.approx(3 * (0.5 + math.sqrt(1.0 / 8.0)), rel=1e-12)
    assert e == pytest.approx(3000.0, rel=1e-12)


def test_whorls_stall_the_stem_by_the_energy_balance() -> None:
    """With an instant speed-up (ample power, a huge acceleration) the stem meets every
    whorl at the feed speed; the re-feeds are then those of the energy balance worked
    whorl by whorl here: F_w > F_max - k d and (F_w - F_net) d_b > m v^2 / 2. Thick
    branches stall a big stem's crown; thin ones and a small stem are pulled through or
    broken by the momentum."""
    f = FeedRollers(power=1e12, acc=1e6)
    big = Tree("big", 0, 0, 0.45, 24.0, species="pine")
    for ratio, tree in ((0.2, big), (0.15, big), (0.15, Tree("s", 0, 0, 0.15, 14.0,
                                                                    species="pine"))):
        head = HarvesterHead(feed=f, branches=Branches(ratio=ratio))
        tp, b = head.taper(tree), head.branches
        _, p = head.work(tree, DENSITY)
        n = 0
        for lg in p.logs:
            m = DENSITY * tp.volume(lg.z0, tree.height)
            for h in b.whorls(tp):
                if not lg.z0 + 0.05 < h < lg.z0 + lg.length - 0.05:  # off the stops
                    continue
                d = tp.diameter(h)
                F_net = f.force - f.resistance(d)
                F_w, d_b = b.force(d), b.branch_diameter(d)
                short = (F_w - F_net) * d_b - 0.5 * m * f.speed_at(d) ** 2
                if F_w > F_net and short > 0:
                    n += refeed(short, m, F_net, d_b, f.speed_at(d), min(f.acc, F_net / m),
                                b.refeed)[0]
        assert p.refeeds == n
        assert (n > 0) == (tree is big and ratio == 0.2)


def test_saw_cut_time_between_its_chip_and_power_bounds() -> None:
    """The bar's swing through a round stem takes at least the longer of the chip-limited
    d / v_max and the power-limited e b (pi d^2 / 4) / P, at most their sum; small stems
    are chip-limited exactly; cut time grows with the diameter. A stem thicker than the
    saw's ``max_cut`` is cut from both sides: the same kerf, one more swing of the bar."""
    saw = Saw()
    ds = np.linspace(0.05, 0.7, 30)
    times = [saw.cut_time(d) - saw.cuts(d) * saw.bar_time for d in ds]
    for d, t in zip(ds, times, strict=True):
        chip = d / saw.max_feed
        power = saw.cutting_energy * saw.kerf * math.pi * d * d / 4 / saw.power
        assert max(chip, power) * (1 - 1e-6) <= t <= chip + power
    d_small = 0.02  # the chord never needs more than the power: chip limit all through
    assert saw.cut_time(d_small) - saw.bar_time == pytest.approx(d_small / saw.max_feed)
    assert np.all(np.diff(times) > 0)
    eps = 1e-6
    assert (saw.cuts(saw.max_cut), saw.cuts(saw.max_cut + eps)) == (1, 2)
    jump = saw.cut_time(saw.max_cut + eps) - saw.cut_time(saw.max_cut)
    assert jump == pytest.approx(saw.bar_time, abs=1e-4)


def test_fall_of_a_uniform_stem_matches_the_rigid_rod() -> None:
    """A stem of constant diameter (taper exponent 0) is a uniform rod pivoting at its
    end: omega^2 = (3 g / L) (cos theta0 - cos theta); time from theta0 to horizontal by
    adaptive quadrature of the closed form."""
    L, theta0 = 18.0, 0.1
    tp = Taper(dbh=0.25, height=L + 0.1, p=0.0, stump=0.1)
    ref = quad(lambda th: 1 / math.sqrt(3 * G / L * (math.cos(theta0) - math.cos(th))),
               theta0, math.pi / 2, limit=200)[0]
    assert fall_time(tp, lean=0.0, push=theta0) == pytest.approx(ref, rel=1e-3)
    # a leaning stem starts further over and falls sooner
    assert fall_time(tp, lean=0.3, push=theta0) < fall_time(tp, lean=0.0, push=theta0)


def test_drive_energy_rolling_plus_kinetic() -> None:
    ch = Chassis(Pose(0, 0, 0), speed=1.0, acc=0.4)
    ch.drive_to(0.0, Pose(12.0, 0.0, 0.0))
    v = ch.drives[0].peak_speed
    e = drive_energy(ch, 20000.0, 0.1, 0.6)
    assert e == pytest.approx((0.1 * 20000 * G * 12.0 + 0.5 * 20000 * v * v) / 0.6)


def test_head_table_is_checked() -> None:
    """The schema's [head] keys are those the head reads; bad keys and values refused."""
    assert set(HEAD["properties"]) == set(KEYS) | set(OWN_KEYS)
    head = HarvesterHead.from_table({"feed_speed": 4.0, "assortment": [
        {"name": "pulp", "lengths": [3.0], "min_top": 0.08}]}, "s.toml")
    assert head.feed.speed == 4.0 and [a.name for a in head.rule] == ["pulp"]
    with pytest.raises(ModelError, match=r"s.toml: \[head\] has unknown keys \['feed'\]"):
        HarvesterHead.from_table({"feed": 4.0}, "s.toml")
    with pytest.raises(ModelError, match="saw_power = -1 must be a number > 0"):
        HarvesterHead.from_table({"saw_power": -1}, "s.toml")
    with pytest.raises(ModelError, match="cannot pull a stem"):
        HarvesterHead(feed=FeedRollers(force=1e3)).work(Tree("b", 0, 0, 0.3, 20.0,
                                                             species="pine"), DENSITY)


@pytest.mark.timeout(180)
def test_a_harvest_timed_by_the_head_logs_every_piece(tmp_path) -> None:
    """Three trees harvested at kinematic fidelity with fell and process timed by the head:
    each phase lasts the head's time (within a control period; a process phase with the
    head's moves between the piles), every log and top is in
    events.json and run.json with its length, top diameter, volume and pile, the logs and
    tops add up to the felled stems' volume (within 1 %), and the energy has its parts."""
    import json

    from cosim.mission import run_mission
    from cosim.paths import models_dir

    text = (models_dir() / "harvest_stand.toml").read_text()
    text = text.replace("length = 50.0 ", "length = 10.0 ").replace("seed = 14", "seed = 2")
    text = text.replace("marked_within = 9.0", "marked_within = 6.0")
    text = text.replace("stump_height = 0.1 ", "stump_height = 0.1\nmax_cut = 0.25 ")
    sc = tmp_path / "two.toml"
    sc.write_text(text)
    run = run_mission(sc, out_dir=tmp_path / "run", fidelity="kinematic", plots=False,
                      overrides={"simulation.step": 0.01, "simulation.output_interval": 0.5})
    sup = run.supervisor
    assert run.result.status == "completed", run.result.info["violations"]
    assert sup.planner.resolver.load is not None  # the crane's speeds with a stem
    assert sup.planner.resolver.flow is not None  # and the pump's flow, at every fidelity
    assert len(sup.felled) >= 2
    timed = [e for e in sup.events if e.message.startswith(("fell for", "process for"))]
    assert len(timed) == 2 * len(sup.felled)
    for e in timed:
        felling, processing = sup.head_work(sup.tree_of(e.phase))
        sorting = sum(m.time for m in sup.pile_moves[sup.tree_of(e.phase)])
        want = felling.duration if e.kind == "fell" else processing.duration + sorting
        t_end = min(x.t for x in sup.events if x.phase == e.phase + 1)
        assert t_end - e.t == pytest.approx(want, abs=0.011)
    # stumps thicker than max_cut: cut from both sides, the head moving around the stem,
    # half its circumference, no faster than the operator's lever
    fellings = [sup.head_work(name)[0] for name in sup.felled]
    assert any(f.cuts == 2 for f in fellings) and any(f.cuts == 1 for f in fellings)
    for f in fellings:
        assert (f.cuts == 2) == (f.stump_diameter > 0.25)
        around = 0.5 * math.pi * f.stump_diameter / sup.planner.vel
        assert f.t_around >= around if f.cuts == 2 else f.t_around == 0.0
    events = json.loads((tmp_path / "run" / "events.json").read_text())
    logs = [e["log"] for e in events if "log" in e]
    info = json.loads((tmp_path / "run" / "run.json").read_text())["productivity"]
    assert len(logs) == len(info["logs"]) > len(sup.felled)
    for lg in logs:
        assert lg["length_m"] > 0 and lg["volume_m3"] > 0 and len(lg["pile_m"]) == 3
        assert lg["top_diameter_m"] >= 0 and lg["tree"] in sup.felled
    assert sum(lg["volume_m3"] for lg in logs) == pytest.approx(info["volume_m3"], rel=0.01)
    assert {lg["assortment"] for lg in logs} >= {"top"}
    parts = info["energy_J"]
    assert parts["crane"] is None  # no hydraulics at kinematic fidelity
    assert parts["saw"] > 0 and parts["feed"] > 0 and parts["chassis_drive"] >= 0
    assert info["e15_time_s"] == pytest.approx(info["productive_time_s"] / (1 - 0.23))
    # the work elements of each tree add up to the mission's
    total = {k: sum(t[k] for t in sup.tree_time.values()) for k in ELEMENT_ORDER}
    for k in ELEMENT_ORDER:
        assert total[k] == pytest.approx(sup.element_time[k], abs=1e-6)


def test_head_time_rises_with_stem_size() -> None:
    """Along Naslund's height curve (bigger stems are taller), felling takes longer for
    every larger stem and felling plus processing rises with it (a stalled whorl falls where
    the stem feeds slower or faster, so a step may drop by up to 1 s), and the number of
    logs never drops."""
    from cosim.sensing.standgen import naslund_height

    head = HarvesterHead()
    rows = []
    for d in np.linspace(0.08, 0.5, 43):
        tree = Tree("a", 0, 0, float(d), float(naslund_height(d, "pine")), species="pine")
        felling, processing = head.work(tree, DENSITY)
        rows.append((felling.duration, felling.duration + processing.duration,
                     len(processing.logs)))
    fell, total, logs = np.array(rows).T
    assert np.all(np.diff(fell) > 0) and np.all(np.diff(total) > -1.0)
    assert np.corrcoef(np.arange(len(total)), total)[0, 1] > 0.95
    assert np.all(np.diff(logs) >= 0) and logs[-1] > logs[0]


def test_a_drag_ends_when_the_measured_boom_arrives(tmp_path) -> None:
    """After the planned path has ended, the drag goes on while the measured tip is away
    from the plan's end or still moving, ends once it has settled there, and ends anyway
    (logged) ``settle_timeout`` s after the plan ended."""
    from cosim.mission.assembly import build_mission_system
    from cosim.mission.scenario import load_scenario
    from cosim.paths import models_dir

    sc = load_scenario(models_dir() / "harvest_stand.toml")
    _, sup, kin = build_mission_system(sc, "kinematic")
    q_end = np.array([0.0, 0.3, 0.9, -1.6, 0.4])
    sup.follower.q_des = q_end.copy()
    lagging = q_end + np.array([0.0, 0.05, 0.0, 0.0, 0.0])  # slew 0.05 rad behind
    sup._arrived_at, sup._tip_prev = None, None
    assert not sup.arrived(10.0, lagging) and not sup.arrived(10.01, lagging)
    assert not sup.arrived(10.02, q_end)        # there, but it moved 0.05 rad in 10 ms
    assert sup.arrived(10.03, q_end)            # settled
    sup._arrived_at, sup._tip_prev = None, None
    timeout = float(sc["control"]["settle_timeout"])
    assert not sup.arrived(20.0, lagging)
    assert sup.arrived(20.0 + timeout + 0.01, lagging)
    assert "did not settle" in sup.events[-1].message


def test_the_reference_time_model_reproduces_the_heureka_examples() -> None:
    """The Heureka documentation's four clear-felling stands (stem volume m^3 under bark,
    stems/ha, surface and slope classes) and their harvester G15 hours per ha."""
    from cosim.mission.time_model import G15_PER_G0, driving_time, felling_processing_time

    for v, n, y, slope, hours in ((0.8, 500, 1, 1, 9.0519), (0.4, 600, 1, 1, 7.540),
                                  (1.5, 700, 1, 2, 20.685), (0.7, 500, 2, 2, 8.5607)):
        per_tree = driving_time(n, y, slope) + float(felling_processing_time(v))
        assert G15_PER_G0 * per_tree * n / 3600.0 == pytest.approx(hours, abs=5e-4)


def test_the_follow_up_model_by_hand() -> None:
    """Eriksson and Lindroos' (2014) final-felling productivity at a 0.3 m^3 mean stem, a
    1000 m^3 site at 200 m^3/ha, worked by hand from their coefficients: ln y = 3.135 +
    0.378 ln 0.3 - 0.072 ln^2 0.3 + 0.066 ln 1000 + 0.056 ln 200 + 0.0365 = 3.3645, y =
    28.92 m^3/PMH, 37.3 s per tree; the time per tree rises with the stem, the
    productivity too (concave in ln v)."""
    from cosim.mission.time_model import stand_time_per_tree

    assert float(stand_time_per_tree(0.3, 1000.0, 200.0)) == pytest.approx(37.34, abs=0.05)
    v = np.linspace(0.05, 2.5, 50)
    t = stand_time_per_tree(v, 1000.0, 200.0)
    assert np.all(np.diff(t) > 0) and np.all(np.diff(3600 * v / t) > 0)


def test_the_element_model_by_hand_and_against_its_own_overall_model() -> None:
    """Nurminen et al. (2006), Scots pine in final felling, at 1 m^3 over bark and two
    assortments, by hand: felling 60 (0.068 + 0.142) = 12.6 s, processing 60 (0.206 +
    0.054 + 0.308) + 1.5 = 35.58 s. Their elements summed agree within 10 % with the same
    paper's overall productivity model, fitted by another technique (Eq. 10: 1.383 + 99.375
    x - 39.824 x^2 m^3 per effective hour) over 0.1-1.75 m^3, the study's stem range."""
    from cosim.mission.time_model import element_times

    e = element_times(1.0)
    assert float(e["felling"]) == pytest.approx(12.6, abs=1e-9)
    assert float(e["processing"]) == pytest.approx(35.58, abs=1e-9)
    x = np.linspace(0.1, 1.75, 30)
    total = sum(element_times(x).values())
    overall = 3600.0 * x / (1.383 + 99.375 * x - 39.824 * x**2)
    assert np.all(np.abs(total / overall - 1.0) < 0.10)
