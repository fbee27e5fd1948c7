"""The Foxglove layout a lab opens a run with (runs on the lab's PC): the arm in
the 3D panel (its URDF from the /robot_description topic, moved by /tf), the
joint angles and the tracking error as plots, in degrees. Built with the
foxglove SDK's layouts; `perseus export` writes it beside the MCAP
(RUN.layout.json: Foxglove's Layouts > Import from file)."""
from foxglove import layouts as fl

COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd")
JOINTS = ("r0", "r1", "r2")


def arm_layout(sample_topic="/perseus/sample"):
    urdf = fl.BaseRendererUrdfLayerSettings(layer_id="foxglove.Urdf", label="PERSEUS arm", source_type="topic",
                                            topic="/robot_description", instance_id="perseus-arm")
    three_d = fl.ThreeDeePanel(title="arm", config=fl.ThreeDeeConfig(layers={"perseus-arm": urdf},
                                                                     follow_tf="base"))

    def plot(title, field, label):
        series = [fl.PlotSeries(value="%s.%s.%s" % (sample_topic, field, j), label=j.upper(), color=COLORS[i],
                                line_style=("solid", "dashed", "dotted")[i]) for i, j in enumerate(JOINTS)]
        return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=series, y_axis_label=label, show_legend=True))

    joints = plot("joints: present (deg)", "present_deg", "deg")
    error = plot("tracking error: goal - present (deg)", "error_deg", "deg")
    plots = fl.SplitContainer(direction="column", items=[fl.SplitItem(content=joints), fl.SplitItem(content=error)])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[fl.SplitItem(content=three_d),
                                                                         fl.SplitItem(content=plots)]))


def arm_layout_json():
    return arm_layout().to_json()
