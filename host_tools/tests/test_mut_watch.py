"""`perseus watch` (perseus.cli.watch) on what `make mutants` found untested
(docs/testing.md): telemetry lines of the wrong length, and the live scene
told "no goal yet" before the first goal is written."""
from perseus.cli import watch
from perseus.link import Event


def test_a_telemetry_line_needs_its_twelve_fields_and_takes_more():
    st = watch.WatchState()
    assert st.feed_telemetry("1,10,smooth,2048,2048,2048,1,2048,2048,2048,1") is None     # 11: cut short
    assert st.samples == 0
    s = st.feed_telemetry("1,10,smooth,2048,2048,2048,1,2040,2048,2048,1,15,99")          # 13: a newer column
    assert s is not None and s["present"] == [2040, 2048, 2048, 1] and s["health"] == 15


class _Scene(object):
    def __init__(self):
        self.goals = []

    def publish_static(self, ns):
        pass

    def publish(self, ns, goal, present, *rest):
        self.goals.append(goal)


def test_the_live_scene_gets_no_goal_until_the_first_is_written():
    scene = _Scene()
    feed = watch.LiveFeed(scene)
    feed.feed(Event("~", "1,10,approach,0,0,0,0,2048,2048,2048,1,15"))
    feed.feed(Event("~", "2,20,approach,2100,2048,2048,1,2050,2048,2048,1,15"))
    feed.feed(Event("~", "3,30,approach,0,0,0,0,2052,2048,2048,1,15"))
    assert scene.goals == [[None] * 4, [2100, 2048, 2048, 1], [0, 0, 0, 0]]
