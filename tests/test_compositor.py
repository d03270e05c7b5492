import threading

import numpy as np
import pytest

from aria.actions.curves import Spline
from aria.actions.compositor import Compositor, Overrides, UnknownAction, UnknownActor, UnknownGroup
from aria.expressions import BASIC_CHANNELS

from core_fixtures import actions

C = {name: i for i, name in enumerate(BASIC_CHANNELS)}


def run_espirro(tabela_i3, expressions, times):
    comp = Compositor(seed=3)
    comp.add_actor("Giggio", tabela_i3, expressions, start_defaults=False)
    events = []
    comp.add_listener(events.append)
    comp.execute("Giggio", "Emocoes", "Espirro", at=0.0)
    rows = [comp.actor_vector(comp.evaluate(t), "Giggio") for t in times]
    return np.array(rows), events, comp


def test_espirro_of_tabela_4_5(tabela_i3, expressions):
    times = np.round(np.arange(0, 11, 0.05), 10)
    v, events, comp = run_espirro(tabela_i3, expressions, times)
    at = {float(t): row for t, row in zip(times, v)}
    # head_x follows its spline (hand-computed 0.956268 at 2 s), inside the action's 0.1 s rise:
    spline = Spline(0, 0, 3.5, 1, 4, -2, 5, -2, 7, 0)
    assert at[0.05][C["head_x"]] == pytest.approx(0.5 * float(spline.value(0.05)))   # action envelope 0.5
    assert at[2.0][C["head_x"]] == pytest.approx(0.956268, abs=1e-6)
    assert at[3.5][C["head_x"]] == pytest.approx(1.0)
    assert at[4.0][C["head_x"]] == pytest.approx(-2.0)
    assert at[5.0][C["head_x"]] == pytest.approx(-2.0)
    assert at[8.0][C["head_x"]] == pytest.approx(0.0, abs=1e-12)
    # the blink starts at 3 s, at once, holds 2.5 s, opens over 2 s
    assert at[2.95][C["blink_left"]] == 0 and at[3.0][C["blink_left"]] == pytest.approx(1.0)
    assert at[6.5][C["blink_right"]] == pytest.approx(0.5) and at[7.5][C["blink_left"]] == 0
    # the yawn opens the mouth over 3 s, holds 0.5 s, closes in 0.5 s
    assert at[1.5][C["ahh"]] == pytest.approx(0.5) and at[3.25][C["ahh"]] == pytest.approx(1.0)
    assert at[3.75][C["ahh"]] == pytest.approx(0.5) and at[4.0][C["ahh"]] == pytest.approx(0.0, abs=1e-12)
    # the whistle at 3.5 s: rises 0.5 s, holds 1 s, falls 2 s
    assert at[3.45][C["ohh"]] == 0 and at[3.75][C["ohh"]] == pytest.approx(0.5)
    assert at[4.5][C["ohh"]] == pytest.approx(1.0) and at[6.0][C["ohh"]] == pytest.approx(0.5)
    # the head shakes only in the last 3 s
    shake = v[:, [C["head_y"], C["head_z"]]]
    assert np.all(shake[times < 7.0] == 0)
    assert np.abs(shake[(times > 7.0) & (times < 8.4)]).max() > 0.05
    assert np.all(shake[times >= 8.4] == 0)
    # the action ends at 10 s
    assert [(e.kind, e.action) for e in events] == [("started", "Espirro"), ("ended", "Espirro")]
    assert events[0].time == 0.0 and events[1].time == pytest.approx(10.0)
    assert np.all(v[times >= 10.0] == 0)
    assert comp.running() == ()


def test_result_does_not_depend_on_the_frame_rate(tabela_i3, expressions):
    # Random curves and triggers are functions of time, not of how often we look.
    def sample(fps):
        comp = Compositor(seed=11)
        comp.add_actor("G", tabela_i3, expressions)
        times = np.arange(0, int(20 * fps)) / fps
        return {round(float(t), 6): comp.actor_vector(comp.evaluate(float(t)), "G") for t in times}
    slow, fast = sample(10), sample(60)
    common = sorted(set(slow) & set(fast))
    assert len(common) >= 190
    for t in common:
        np.testing.assert_allclose(slow[t], fast[t], atol=1e-9)


def test_seed_reproduces_and_differs(tabela_i3, expressions):
    def run(seed):
        comp = Compositor(seed=seed)
        comp.add_actor("G", tabela_i3, expressions)
        return np.array([comp.evaluate(t / 30) for t in range(300)])
    assert np.array_equal(run(5), run(5))
    assert not np.array_equal(run(5), run(6))


def test_breathing_runs_by_default_and_resumes(tabela_i3, expressions):
    comp = Compositor(seed=2)
    comp.add_actor("G", tabela_i3, expressions)
    comp.evaluate(0.0)
    (nao, emo, all_group) = comp.groups("G")
    assert nao.active == "respirar" and emo.active is None and all_group.name == "All"
    # Another action of the same group supersedes breathing; when it falls, breathing returns.
    comp.execute("G", "NaoIntencionais", "pisca", Overrides(time_in=0.2, time_dur=1.0, time_out=0.5))
    comp.evaluate(0.1)
    states = {g.name: g for g in comp.groups("G")}
    assert states["NaoIntencionais"].active == "pisca"
    # respirar has tout 0, so superseding it ends it at once
    assert [r.action for r in states["NaoIntencionais"].running] == ["pisca"]
    comp.evaluate(1.4)            # pisca began its fall at 0.1 + 1.2
    states = {g.name: g for g in comp.groups("G")}
    assert states["NaoIntencionais"].active == "respirar"
    # A stopped default stays stopped; stopping the group restarts nothing.
    comp.stop_action("G", "NaoIntencionais", "respirar")
    comp.evaluate(2.0)
    assert {g.name: g for g in comp.groups("G")}["NaoIntencionais"].active is None


def test_all_group_runs_two_actions_of_one_group(tabela_i3, expressions):
    comp = Compositor(seed=2)
    comp.add_actor("G", tabela_i3, expressions, start_defaults=False)
    comp.execute("G", "Emocoes", "feliz", at=0.0)
    comp.execute("G", "All", "MedoBarata", at=0.0)
    v = comp.actor_vector(comp.evaluate(2.0), "G")
    states = {g.name: g for g in comp.groups("G")}
    assert states["Emocoes"].active == "feliz" and states["All"].active == "MedoBarata"
    assert v[C["smile_left"]] != 0 and v[C["brow_left"]] != 0    # both show at once
    # Within one group the second would have replaced the first:
    comp.execute("G", "Emocoes", "triste", at=2.0)
    comp.evaluate(2.01)
    assert {g.name: g for g in comp.groups("G")}["Emocoes"].active == "triste"


def test_overrides_intensity_and_times(expressions):
    text = "ActionGroup G\nAction a 1 1 1\n  ahh 0 0 0 0 constante 1\n"
    comp = Compositor(seed=1)
    comp.add_actor("A", actions(text), expressions, start_defaults=False)
    comp.execute("A", "G", "a", Overrides(intensity=0.5, time_start=1.0, time_in=2.0, time_dur=0.0,
                                          time_out=4.0), at=0.0)
    samples = {t: comp.actor_vector(comp.evaluate(t), "A")[0] for t in (0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 8.0)}
    assert samples[0.5] == 0 and samples[1.0] == 0           # TimeStart delays it
    assert samples[2.0] == pytest.approx(0.25)               # half way up, intensity 0.5
    assert samples[3.0] == pytest.approx(0.5)
    assert samples[5.0] == pytest.approx(0.25)               # falling over 4 s
    assert samples[7.0] == 0 and samples[8.0] == 0
    with pytest.raises(ValueError):
        Overrides(time_in=-1)


def test_stop_falls_from_current_level_and_ids(expressions):
    text = "ActionGroup G\nAction a 2 10 1\n  ahh 0 0 0 0 constante 1\n"
    comp = Compositor(seed=1)
    comp.add_actor("A", actions(text), expressions, start_defaults=False)
    comp.add_actor("B", actions(text), expressions, start_defaults=False)
    events = []
    comp.add_listener(events.append)
    first = comp.execute("A", "G", "a", at=0.0)
    second = comp.execute("B", "G", "a", at=0.0)
    assert second > first                                     # ids are unique across actors
    comp.stop(first, at=1.0)                                  # level 0.5 then, tout 1 s
    a_values = []
    for t in (0.5, 1.0, 1.5, 2.0, 2.5):
        values = comp.evaluate(t)
        a_values.append(comp.actor_vector(values, "A")[0])
    assert a_values == pytest.approx([0.25, 0.5, 0.25, 0.0, 0.0])
    assert comp.actor_vector(values, "B")[0] == pytest.approx(1.0)   # B untouched
    comp.stop_group("B", "G", at=3.0)
    comp.evaluate(3.5)
    comp.evaluate(4.5)
    assert [(e.kind, e.instance, e.time) for e in events] == [
        ("started", first, 0.0), ("started", second, 0.0), ("ended", first, 2.0), ("ended", second, 4.0)]


def test_unknown_names_raise_at_once(tabela_i3, expressions):
    comp = Compositor(seed=1)
    comp.add_actor("G", tabela_i3, expressions)
    with pytest.raises(UnknownActor):
        comp.execute("giggio", "Emocoes", "feliz")
    with pytest.raises(UnknownGroup):
        comp.execute("G", "emocoes", "feliz")
    with pytest.raises(UnknownAction):
        comp.execute("G", "Emocoes", "Feliz")
    with pytest.raises(ValueError):
        comp.set_transparency("G", "Emocoes", 1.5)


def test_random_action_is_seeded(tabela_i3, expressions):
    def picks(seed):
        comp = Compositor(seed=seed)
        comp.add_actor("G", tabela_i3, expressions)
        return [comp.execute_random("G", "Emocoes")[1] for _ in range(12)]
    assert picks(4) == picks(4)
    assert set(picks(4)) <= {"Espirro", "triste", "feliz", "MedoBarata", "assobio"}
    assert len(set(picks(4))) > 1


def test_reload_replaces_definitions_without_disturbing_running(expressions):
    old = actions("ActionGroup G\nAction a 0 0 0\n  ahh 0 0 0 0 constante 1\n")
    new = actions("ActionGroup G\nAction a 0 0 0\n  ahh 0 0 0 0 constante 0.25\n"
                  "ActionGroup H 0 b\nAction b 0 0 0\n  ohh 0 0 0 0 constante 1\n")
    comp = Compositor(seed=1)
    comp.add_actor("A", old, expressions, start_defaults=False)
    running = comp.execute("A", "G", "a", at=0.0)
    comp.evaluate(0.0)
    comp.replace_actions("A", new)
    v = comp.actor_vector(comp.evaluate(0.5), "A")
    assert v[C["ahh"]] == pytest.approx(1.0)           # the running instance keeps its definition
    assert v[C["ohh"]] == pytest.approx(1.0)           # the new group's default started
    assert running in comp.running()
    comp.execute("A", "G", "a", at=1.0)                # a new start uses the new file
    assert comp.actor_vector(comp.evaluate(1.0), "A")[C["ahh"]] == pytest.approx(0.25)
    assert [g.name for g in comp.groups("A")] == ["G", "H", "All"]


def test_commands_from_many_threads_apply_together(tabela_i3, expressions):
    comp = Compositor(seed=1)
    for name in ("A", "B", "C", "D"):
        comp.add_actor(name, tabela_i3, expressions, start_defaults=False)
    comp.evaluate(0.0)
    barrier = threading.Barrier(4)

    def send(name):
        barrier.wait()
        for _ in range(50):
            comp.execute(name, "Emocoes", "feliz")
    threads = [threading.Thread(target=send, args=(n,)) for n in ("A", "B", "C", "D")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    comp.evaluate(1.0)                  # all 200 commands apply in this one frame, at t = 1
    values = comp.evaluate(1.5)
    assert np.all(values[:, C["smile_left"]] != 0)
    # Each start superseded the one before in the same instant, at level 0: only the last remains.
    assert len(comp.running()) == 4
    states = [{g.name: g for g in comp.groups(n)}["Emocoes"] for n in ("A", "B", "C", "D")]
    assert all(s.active == "feliz" and len(s.running) == 1 for s in states)


def test_time_runs_forward_only(tabela_i3, expressions):
    comp = Compositor(seed=1)
    comp.add_actor("G", tabela_i3, expressions)
    comp.evaluate(1.0)
    with pytest.raises(ValueError, match="forward"):
        comp.evaluate(0.5)


def test_reloaded_action_files_are_freed_once_their_instances_end():
    # The plain path's per-action cache (Compositor._plain_statics) held every action it had seen, so each
    # reload of an action file kept the old file alive for the rest of the show (50 reloads: 50 files).
    import gc
    import weakref

    from core_fixtures import plain_expressions
    text = "ActionGroup G 0\n  Action a 0 0.1 0\n    feliz 0 0 0 0 ruido 1 1 0\n"
    comp = Compositor(seed=1)
    comp.add_actor("A", actions(text), plain_expressions())
    t, alive, moved = 0.0, [], 0.0
    for _ in range(50):
        reloaded = actions(text)
        alive.append(weakref.ref(next(iter(reloaded.all_actions()))))
        comp.replace_actions("A", reloaded, at=t)
        comp.execute("A", "G", "a", at=t)
        for _ in range(10):
            t += 0.05
            moved = max(moved, float(np.abs(comp.evaluate(t)).max()))
        del reloaded
    gc.collect()
    assert moved > 0
    # the file in use, and the one before (execute reads the definition when called, before the reload applies)
    assert sum(ref() is not None for ref in alive) <= 2
