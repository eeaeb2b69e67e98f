"""First contact, as a ROS user starts a graph by hand: every node script's --help, without ROS;
a plant started alone that says what it waits for; a node that dies before step 0 ending the run
at once (or respawned); a monitored plant waiting at its end for a monitor that joins late; the
graph typed into separate terminals, in two orders, equal to the reference runner bit for bit."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import rclpy
from graph_helpers import CONFIG, node_pid, shortened_paper, shortened_scenario, wait_for_subscriber
from rclpy.executors import SingleThreadedExecutor
from rclpy.time import Time
from std_msgs.msg import String

from hhel_analysis.analysis import analyse_bag
from hhel_analysis.bag_reader import bag_summary
from hhel_bringup.isolation import ENV_LOCK_DIR, isolated_environment, reserve_domain_id
from hhel_msgs_py import contract
from hhel_msgs_py import graph as graph_module
from hhel_msgs_py import node as hhel_node
from hhel_msgs_py.algorithm import AlgorithmNode
from hhel_msgs_py.graph import GraphView
from hhel_plant.stepping import SteppingNode
from hhel_spec.runner import run_reference
from hhel_spec.scenario import load_scenario

NO_ROS = {**os.environ, "ROS_DOMAIN_ID": "not-a-domain-id"}
"""An environment in which rclpy.init fails: a script that created a ROS context would fail in it."""
SCRIPTS = {
    "plant": (("hhel_plant",), "fail_safe.*", "/axle1..8/torque_cmd", "/locomotive/truth"),
    "train": (("hhel_plant.train_node",), "startup_timeout", "/loco1/locomotive/traction", "/train/odometry"),
    "observer": (("hhel_observer",), "ntsmo.*", "/axle1/motor_state", "/axle1/mu_hat"),
    "seeker": (("hhel_smes",), "smes.*", "/axle1/mu_hat", "/axle1/creep_ref"),
    "controller": (("hhel_ablf",), "ablf.*", "/axle1/{creep_ref,motor_state,mu_hat}", "/axle1/torque_cmd"),
    "dac": (("hhel_dac",), "dac.*", "/axle1/{motor_state,mu_hat}", "/axle1/torque_cmd"),
    "any role": (("hhel_msgs_py.algorithm", "seeker"), "smes.*", "/axle1/mu_hat", "/axle1/creep_ref"),
    "sander": (("hhel_msgs_py.sander",), "slip_triggered.*", "/axle1..8/motor_state", "/locomotive/sand_cmd"),
    "recorder": (("hhel_bringup.recorder",), "drain_timeout", "/axle1..8/{creep_ref,motor_state,mu_hat,torque_cmd",
                 "/hhel/published"),
}
"""Script -> (python -m arguments, a parameter its help lists, a topic it reads, one it writes)."""


def run_script(arguments: tuple[str, ...], *more: str) -> subprocess.CompletedProcess:
    """`python -m ARGUMENTS MORE...` in NO_ROS."""
    return subprocess.run([sys.executable, "-m", *arguments, *more], env=NO_ROS, capture_output=True, text=True,
                          timeout=120)


def test_no_ros_context_can_be_made_without_a_valid_domain():
    made = subprocess.run([sys.executable, "-c", "import rclpy; rclpy.init()"], env=NO_ROS, capture_output=True,
                          text=True, timeout=120)
    assert made.returncode != 0 and "ROS_DOMAIN_ID is not an integral number" in made.stderr


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_node_script_has_a_help_and_starts_no_ros_for_it(script):
    arguments, parameter, read, written = SCRIPTS[script]
    shown = run_script(arguments, "--help")
    assert shown.returncode == 0 and shown.stderr == "", shown.stderr
    text = shown.stdout
    assert text.startswith("usage: python -m " + " ".join(arguments))
    assert "parameters (defaults of scenario" in text and f"  {parameter}" in text
    assert "  scenario " in text and "  stack " in text and "  record " in text
    reads = text.split("  reads   ")[1].split("  writes  ")[0]
    writes = text.split("  writes  ")[1].split("\n\n")[0]
    assert read in reads and written in writes
    assert "--ros-args" in text and "python -m hhel_bringup --out runs/NAME --domain-id 42" in text
    assert len(text.splitlines()) < 70


def test_the_help_follows_the_command_line():
    observer = SCRIPTS["observer"][0]
    assert run_script(observer, "-h").stdout == run_script(observer, "--help").stdout
    fdso = run_script(observer, "--help", "--ros-args", "-r", "__ns:=/axle3", "-p", "kind:=fdso").stdout
    assert "fdso.*" in fdso and "ntsmo.*" not in fdso and "/axle3/mu_hat" in fdso
    consist = run_script(SCRIPTS["plant"][0], "--help", "--ros-args", "-p", "scenario:=consist").stdout
    assert "defaults of scenario consist" in consist and "/loco1/axle1..8/torque_cmd" in consist
    bad = run_script(SCRIPTS["plant"][0], "--help", "--ros-args", "-p", "scenario:=no-such-scenario")
    assert bad.returncode == 2 and len(bad.stderr.splitlines()) == 1 and "no-such-scenario" in bad.stderr
    unsanded = run_script(SCRIPTS["sander"][0], "--help", "--ros-args", "-p", "scenario:=paper")
    assert unsanded.returncode == 2 and "scenario paper has no sanders (section sanding)" in unsanded.stderr
    generic = run_script(("hhel_msgs_py.algorithm",), "--help")
    assert generic.returncode == 0 and "ROLE one of observer, seeker, controller" in generic.stdout


class Terminal:
    """A command typed into a terminal of its own: `python ARGUMENTS` in its own session, its
    output (stdout and stderr) read line by line as it comes, each line with when it came."""

    def __init__(self, arguments: list[str], environment: dict[str, str]) -> None:
        self.process = subprocess.Popen([sys.executable, *arguments], env=environment, stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, text=True, start_new_session=True)
        self.lines: list[tuple[float, str]] = []
        self.reader = threading.Thread(target=self.read, daemon=True)
        self.reader.start()

    def read(self) -> None:
        """Keep every line with its time.monotonic()."""
        for line in self.process.stdout:
            self.lines.append((time.monotonic(), line))

    @property
    def output(self) -> str:
        """Everything printed so far."""
        return "".join(line for _, line in list(self.lines))

    def wait_for(self, text: str, timeout: float = 300.0) -> tuple[float, str]:
        """(when, line) of the first line holding `text`; AssertionError after `timeout` s or once the
        process ended without printing it."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = [(when, line) for when, line in list(self.lines) if text in line]
            if found:
                return found[0]
            if self.process.poll() is not None and not self.reader.is_alive():
                break
            time.sleep(0.05)
        raise AssertionError(f"no {text!r} in:\n{self.output}")

    def finish(self, timeout: float = 300.0) -> int:
        """Wait for the command to end; its exit code."""
        code = self.process.wait(timeout)
        self.reader.join(30)
        return code

    def close(self) -> None:
        """Ctrl-C if it still runs (SIGKILL if that does not end it)."""
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGINT)
            try:
                self.process.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()


def wait_for_text(path: Path, text: str, timeout: float = 300.0) -> None:
    """Return once the file at `path` holds `text`."""
    deadline = time.monotonic() + timeout
    while not (path.exists() and text in path.read_text(errors="replace")):
        assert time.monotonic() < deadline, f"no {text!r} in {path}"
        time.sleep(0.05)


def test_a_plant_started_alone_says_what_it_waits_for_and_ctrl_c_ends_it(tmp_path):
    with reserve_domain_id() as reservation:
        plant = Terminal(["-m", "hhel_plant", "--ros-args", "--params-file", str(CONFIG / "paper.params.yaml")],
                         isolated_environment(reservation.domain_id))
        try:
            plant.wait_for("waiting for 24 of 24 nodes: /axle1..8/{controller,observer,seeker}")
            plant.wait_for("    python -m hhel_msgs_py.algorithm controller --ros-args -r __ns:=/axle1 -p kind:=ablf")
            os.killpg(plant.process.pid, signal.SIGINT)
            code = plant.finish(60)
        finally:
            plant.close()
    assert code == 0 and "Traceback" not in plant.output
    assert f"python -m hhel_bringup --domain-id {reservation.domain_id} --out runs/NAME --no-record --nodes '/axle*'" \
        in plant.output
    assert "graph ready" not in plant.output and "published: /hhel/scenario=1, /hhel/status=1" in plant.output


def test_a_start_up_limit_counts_time_without_progress(tmp_path):
    """-p startup_timeout:=S ends a plant whose graph makes no progress for S s (exit 3, naming
    what is missing); one that keeps coming nearer to step 0 goes on (the fake clock below)."""
    with reserve_domain_id() as reservation:
        plant = Terminal(["-m", "hhel_plant", "--ros-args", "-p", "startup_timeout:=1.0"],
                         isolated_environment(reservation.domain_id))
        try:
            code = plant.finish(60)
        finally:
            plant.close()
    assert code == 3 and "Traceback" not in plant.output
    assert "graph not ready: no progress for 1.0 s: waiting for 24 of 24 nodes" in plant.output

    class Steady:
        """A steady clock that reads `seconds`."""
        seconds = 0.0

        def now(self):
            return Time(nanoseconds=int(self.seconds * 1e9))

    waiting = SimpleNamespace(steady=Steady(), progress=(Time(), (float("inf"), float("inf"))))
    stalled = [SteppingNode.stalled_for(waiting, missing, problems)
               for waiting.steady.seconds, missing, problems in
               [(0.0, 24, 30), (50.0, 24, 30), (90.0, 23, 40), (140.0, 23, 40), (150.0, 23, 12), (155.0, 24, 1)]]
    assert stalled == [0.0, 50.0, 0.0, 50.0, 0.0, 5.0]


LATE_MONITOR = """
import pathlib, sys, time, rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
rclpy.init()
go = pathlib.Path(sys.argv[1])
while not go.exists():
    time.sleep(0.01)
node = rclpy.create_node('monitor')
states = []
node.create_subscription(String, '/hhel/status', lambda message: states.append(message.data),
                         QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                    durability=DurabilityPolicy.TRANSIENT_LOCAL))
deadline = time.monotonic() + 60
while not any('state: finished' in state for state in states) and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
print('heard: ' + (states[-1].splitlines()[0] if states else 'nothing'), flush=True)
"""
"""A /monitor (as the orchestrator's is named) that subscribes to /hhel/status only once the file
argv[1] exists, then prints the first line of the last status it heard."""


def test_a_monitored_plant_waits_at_its_end_for_a_monitor_that_joins_late(tmp_path):
    """With monitored:=true, as the orchestrator starts it, the plant does not exit before the
    orchestrator's /monitor has matched /hhel/status: a monitor that joins only after the run
    finished (a short run can end before the monitor discovered the plant) hears how it ended."""
    scenario = shortened_scenario("paper", tmp_path / "one.yaml", 0.05, locomotive={"axle_count": 1})
    given = ["-p", f"scenario:={scenario}"]
    go = tmp_path / "go"
    with reserve_domain_id() as reservation:
        environment = isolated_environment(reservation.domain_id)
        terminals = [Terminal(["-c", LATE_MONITOR, str(go)], environment),
                     Terminal(["-m", "hhel_plant", "--ros-args", "-p", "monitored:=true", *given], environment)]
        terminals += [Terminal(["-m", "hhel_msgs_py.algorithm", role, "--ros-args", "-r", "__ns:=/axle1",
                                "-p", f"kind:={kind}", *given], environment)
                      for role, kind in (("observer", "ntsmo"), ("seeker", "smes"), ("controller", "ablf"))]
        monitor, plant = terminals[:2]
        try:
            plant.wait_for("finished 50 steps")
            go.touch()
            assert plant.finish(60) == 0, plant.output
            assert monitor.finish(90) == 0 and "heard: state: finished" in monitor.output, monitor.output + plant.output
        finally:
            for terminal in terminals:
                terminal.close()


def killed_before_step_0(tmp_path: Path, *options: str) -> tuple[Terminal, int, float]:
    """A one-axle run, one process per node, without /axle1/controller (so it cannot start) and
    with `options`; its /axle1/observer SIGKILLed once the plant waits for nothing else: the
    orchestrator, its domain, when the observer was killed."""
    scenario = shortened_scenario("paper", tmp_path / "one.yaml", 0.5, locomotive={"axle_count": 1})
    run = Terminal(["-m", "hhel_bringup", "--out", str(tmp_path / "run"), "--scenario", str(scenario), "--mode",
                    "processes", "--no-record", "--nodes", "/plant", "/axle1/observer", "/axle1/seeker", *options],
                   dict(os.environ))
    domain_id = int(re.search(r"ROS_DOMAIN_ID=(\d+)", run.wait_for("ROS_DOMAIN_ID=")[1]).group(1))
    wait_for_text(tmp_path / "run" / "logs" / "plant.log", "waiting for 1 of 3 nodes: /axle1/controller")
    os.kill(node_pid(domain_id, "observer", "/axle1"), signal.SIGKILL)
    return run, domain_id, time.monotonic()


def test_a_node_dead_before_step_0_ends_the_run_at_once_naming_it(tmp_path, figures):
    run, _, killed = killed_before_step_0(tmp_path)
    try:
        stopped, _ = run.wait_for("before step 0")  # the run's error, after the other nodes were stopped
        code = run.finish()
        ended = time.monotonic()
    finally:
        run.close()
    assert code == 1
    log = tmp_path / "run" / "logs" / "axle1_observer.log"
    assert f"/axle1/observer exited with code -9 (SIGKILL) before step 0; the end of its log ({log}):" in run.output
    assert "started in ROS_DOMAIN_ID=" in log.read_text()  # its first line, all it logged before step 0
    assert all(line in run.output for line in log.read_text().splitlines()[-3:])
    assert "stopped before step 0: nothing to analyse" not in run.output  # not recorded at all: nothing to say
    figures.append(f"a node killed before step 0: the run stopped, naming it, {stopped - killed:.2f} s after its "
                   f"death; the orchestrator's process ended {ended - killed:.2f} s after it")


def test_a_node_dead_before_step_0_is_respawned_with_respawn_and_the_run_starts(tmp_path):
    run, domain_id, _ = killed_before_step_0(tmp_path, "--respawn")
    controller = None
    try:
        run.wait_for("/axle1/observer respawned")
        controller = Terminal(["-m", "hhel_ablf", "--ros-args", "-r", "__ns:=/axle1",
                               "-p", f"scenario:={tmp_path / 'one.yaml'}"], isolated_environment(domain_id))
        code = run.finish()
        assert controller.finish(60) == 0, controller.output
    finally:
        run.close()
        if controller is not None:
            controller.close()
    assert code == 0, run.output
    assert "stopped" not in run.output and "500 steps" in (tmp_path / "run" / "logs" / "plant.log").read_text()


ORDERS = {"plant first": ("plant", "axles", "echo", "recorder"), "plant last": ("recorder", "axles", "echo", "plant")}
"""The commands in the order typed, each in a terminal of its own (docs/architecture.md#by-hand)."""


@pytest.mark.parametrize("order", ORDERS)
def test_a_graph_started_by_hand_runs_once_its_last_node_joins_and_equals_the_reference(tmp_path, order, figures):
    scenario = shortened_paper(tmp_path / "short.yaml", 0.5)
    bag, typed = tmp_path / "bag", ORDERS[order]
    reservation = reserve_domain_id()
    environment = isolated_environment(reservation.domain_id)
    paper_file = ("--params-file", str(CONFIG / "paper.params.yaml"), "-p", "duration:=0.5")  # the paper's 15 s, cut
    commands = {
        "plant": ["-m", "hhel_plant", "--ros-args", *(paper_file if typed[0] == "plant" else ()),
                  "-p", f"scenario:={scenario}", "-p", "record:=true"],
        "axles": ["-m", "hhel_bringup", "--domain-id", str(reservation.domain_id), "--out", str(tmp_path / "axles"),
                  "--scenario", str(scenario), "--nodes", "/axle*"],
        "echo": ["-m", "hhel_msgs_py", "echo", "/axle1/mu_hat", "--once", "--timeout", "300"],
        "recorder": ["-m", "hhel_bringup.recorder", "--ros-args", "-p", f"scenario:={scenario}", "-p", "record:=true",
                     "-p", f"bag:={bag}"],
    }
    own_locks = {**environment, ENV_LOCK_DIR: str(tmp_path / "locks")}  # its --domain-id is the one this test holds
    terminals: dict[str, Terminal] = {}
    try:
        for name in typed:
            if name == typed[-1] and "plant" in terminals:  # the plant waits for the last node: it has not begun
                terminals["plant"].wait_for(f"waiting for 1 of 25 nodes: {group_of(name)}")
                assert "step 0" not in terminals["plant"].output
            last = time.monotonic()
            terminals[name] = Terminal(commands[name], own_locks if name == "axles" else environment)
            if name == "plant" and name != typed[-1]:
                terminals["plant"].wait_for("waiting for 25 of 25 nodes: /axle1..8/{controller,observer,seeker}, "
                                            "/recorder")
                terminals["plant"].wait_for(f"    python -m hhel_bringup --domain-id {reservation.domain_id} --out "
                                            f"runs/NAME --scenario {scenario} --nodes '/axle*' /recorder")
            if name == "echo":
                wait_for_subscriber(reservation.domain_id, "/axle1/mu_hat", "_hhel_echo_")
        began, _ = terminals["plant"].wait_for("graph ready: step 0")
        codes = {name: terminal.finish() for name, terminal in terminals.items()}
    finally:
        for terminal in terminals.values():
            terminal.close()
        reservation.release()
    assert codes == dict.fromkeys(typed, 0), {name: terminals[name].output[-2000:] for name in typed}
    assert "vector:\n  x: " in terminals["echo"].output
    report = subprocess.run([sys.executable, "-m", "hhel_analysis", "report", str(bag), "--out", str(tmp_path / "a")],
                            capture_output=True, text=True, timeout=300)
    assert report.returncode == 0 and (tmp_path / "a" / "report.md").exists(), report.stderr
    summary = bag_summary(bag)
    assert summary.count_differences() == {} and summary.unverified() == []
    graph = analyse_bag(bag).run.record
    reference = run_reference(load_scenario(str(scenario)), "smes-ablf", "ntsmo").record
    for name, array in reference.numeric_arrays().items():
        np.testing.assert_array_equal(getattr(graph, name), array, err_msg=name)
    figures.append(f"graph started by hand ({order}): step 0 {began - last:.2f} s after the last command was typed")


def group_of(command: str) -> str:
    """The nodes a command of ORDERS starts, as the plant's start-up log names them."""
    return {"recorder": "/recorder", "axles": "/axle1..8/{controller,observer,seeker}"}[command]


@pytest.mark.parametrize("held", ["publishing /hhel/published", "loading its scenario"])
def test_a_node_of_ours_is_never_shown_as_foreign_while_it_is_still_being_built(monkeypatch, held):
    """A reader of the topology that the graph shows by name is waited for unless it is someone
    else's node (a topic of its own, no /hhel/published publisher: GraphView.foreign). A node of
    ours held in its constructor, just before it publishes /hhel/published (its /rosout and
    /parameter_events shown) or while its scenario is loaded (/hhel/published shown), is never
    taken for one: processes-mode runs on a loaded machine took step 0 while the recorder was
    being built so, and their bags had no step 0."""
    holding, release = threading.Event(), threading.Event()

    def hold() -> None:
        holding.set()
        release.wait(120)

    def slow_load(*args, **kwargs):
        hold()
        return load_scenario(*args, **kwargs)

    def slow_publisher(node, kind, topic, *args, **kwargs):
        if topic == contract.PUBLISHED:
            hold()
        return rclpy.node.Node.create_publisher(node, kind, topic, *args, **kwargs)

    if held == "loading its scenario":
        monkeypatch.setattr(hhel_node, "load_scenario", slow_load)
    else:
        monkeypatch.setattr(hhel_node.HhelNode, "create_publisher", slow_publisher)
    with reserve_domain_id() as reservation:
        for key, value in isolated_environment(reservation.domain_id).items():
            monkeypatch.setenv(key, value)
        contexts = [rclpy.Context(), rclpy.Context()]
        for context in contexts:
            rclpy.init(context=context, domain_id=reservation.domain_id)
        built: list = []
        builder = threading.Thread(target=lambda: built.append(
            AlgorithmNode.for_role("observer", "ntsmo")(["--ros-args", "-r", "__ns:=/axle1"], contexts[1])))
        probe = rclpy.create_node("probe", context=contexts[0])
        try:
            builder.start()
            assert holding.wait(60)
            graph, deadline, judged = GraphView(probe), time.monotonic() + 30, []
            while time.monotonic() < deadline and len(judged) < 20:
                shown = "/axle1/observer" in probe.get_fully_qualified_node_names()
                if shown and probe.get_publisher_names_and_types_by_node("observer", "/axle1"):
                    judged.append(graph.foreign("/axle1/observer"))
                time.sleep(0.05)
            assert len(judged) == 20 and not any(judged) and not built  # its constructor still waiting
        finally:
            release.set()
            builder.join(120)
            for node in [*built, probe]:
                node.destroy_node()
            for context in contexts:
                rclpy.try_shutdown(context=context)


def test_a_reader_whose_name_came_before_its_endpoints_is_waited_for():
    """A node's name and its endpoints reach a graph apart (ros_discovery_info, DDS discovery):
    on a loaded machine an observer once saw /recorder by name with none of its endpoints, took
    it for someone else's node that does not read /axle2/mu_hat, published step 0 before the
    recorder subscribed, and the bag had no step 0 of it; later a plant saw the recorder's
    /rosout and /parameter_events without its /hhel/published, and lost step 0 so again. Such a
    reader is waited for; once the graph shows a topic of its own without /hhel/published and it
    has not subscribed, it is not."""
    shown: dict[str, list] = {"/recorder": []}

    def publishers_of(name, namespace):
        node = f"{namespace.rstrip('/')}/{name}"
        if node not in shown:
            raise rclpy.node.NodeNameNonExistentError("no such node")
        return shown[node]

    view = GraphView(SimpleNamespace(get_subscriptions_info_by_topic=lambda topic: [],
                                     get_publisher_names_and_types_by_node=publishers_of))
    publisher = SimpleNamespace(topic_name="/axle2/mu_hat", qos_profile=hhel_node.STEP_QOS,
                                get_subscription_count=lambda: 0)
    every_nodes = [("/rosout", ["rcl_interfaces/msg/Log"]),
                   ("/parameter_events", ["rcl_interfaces/msg/ParameterEvent"])]
    for publishers in ([], every_nodes, every_nodes + [(contract.PUBLISHED, ["std_msgs/msg/String"])],
                       every_nodes + [(contract.PUBLISHED, ["std_msgs/msg/String"]), ("/axle2/torque_cmd", ["x"])]):
        shown["/recorder"] = publishers
        assert view.unready(publisher, ("/recorder",))[0].unsubscribed == ("/recorder",)
    assert view.unready(publisher, ("/not_yet_named",))[0].unsubscribed == ("/not_yet_named",)
    shown["/recorder"] = every_nodes + [("/bag_status", ["std_msgs/msg/String"])]
    assert not view.unready(publisher, ("/recorder",))[0]


def test_a_dead_readers_subscription_does_not_stand_for_its_respawned_instance():
    """A node killed before step 0 keeps its subscriptions in the graph, matched, until its lease
    runs out: the plant counted the dead observer's for its respawned instance, took step 0
    before the new one subscribed, and the run hung at step 0. Forgotten (HhelNode.forget_readers),
    they count neither as the observer's subscription nor among the matches."""
    def subscription(gid: int) -> SimpleNamespace:
        return SimpleNamespace(node_name="observer", node_namespace="/axle1", qos_profile=hhel_node.STEP_QOS,
                               endpoint_gid=[gid] * 16)

    shown = [subscription(1)]
    view = GraphView(SimpleNamespace(get_subscriptions_info_by_topic=lambda topic: list(shown),
                                     get_publisher_names_and_types_by_node=lambda name, namespace: [
                                         (contract.PUBLISHED, ["std_msgs/msg/String"])]))
    matched = [1]
    publisher = SimpleNamespace(topic_name="/axle1/motor_state", qos_profile=hhel_node.STEP_QOS,
                                get_subscription_count=lambda: matched[0])
    assert not view.unready(publisher, ("/axle1/observer",))[0]  # the dead one stands for it
    view.forget([tuple([1] * 16)], 60.0)
    assert view.unready(publisher, ("/axle1/observer",))[0].unsubscribed == ("/axle1/observer",)
    shown.append(subscription(2))  # the respawned instance subscribes, not matched yet
    state = view.unready(publisher, ("/axle1/observer",))[0]
    assert state.unsubscribed == () and state.unmatched == 1
    matched[0] = 2
    assert not view.unready(publisher, ("/axle1/observer",))[0]
    view.forget([tuple([1] * 16)], 0.0)  # the forgetting has lapsed: counted again
    assert view.unready(publisher, ("/axle1/observer",))[0].unmatched == 0


@pytest.mark.parametrize("state", ["waiting", "running"])
def test_an_algorithm_node_holding_its_first_output_forgets_a_dead_readers_subscription(monkeypatch, state):
    """As the plant (above), an observer that has not sent its first estimate of a run not begun
    follows /hhel/faults: once told that /axle1/seeker exited, the seeker's subscription of
    /axle1/mu_hat (a dead process's stays in the graph until its lease runs out; here the node
    lives on) no longer stands for it, and the first estimate waits for a new one. Respawned
    into a running graph, an observer forgets no one: the deaths it hears of may be its peers'
    that were respawned with it, their new subscriptions under the same names."""
    with reserve_domain_id() as reservation:
        for key, value in isolated_environment(reservation.domain_id).items():
            monkeypatch.setenv(key, value)
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=reservation.domain_id)
        arguments = ["--ros-args", "-r", "__ns:=/axle1"]
        observer = AlgorithmNode.for_role("observer", "ntsmo")(arguments, context)
        seeker = AlgorithmNode.for_role("seeker", "smes")(arguments, context)
        orchestrator = rclpy.create_node("orchestrator", context=context)
        faults = orchestrator.create_publisher(String, contract.FAULTS, hhel_node.LATCHED_QOS)
        status = orchestrator.create_publisher(String, contract.STATUS, hhel_node.LATCHED_QOS)
        status.publish(String(data=contract.status_text(state, 0)))
        executor = SingleThreadedExecutor(context=context)
        for node in (observer, seeker, orchestrator):
            executor.add_node(node)

        def seeker_counted(wanted: bool) -> bool:
            """Spin until the observer counts the seeker's subscription (or, not wanted, does not)."""
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
                waiting = [line for line in observer.readers_missing() if line.startswith("/axle1/seeker ")]
                if (not waiting) == wanted and observer.status_heard:
                    return True
            return False

        try:
            assert seeker_counted(True)
            faults.publish(String(data=contract.fault_text("/axle1/seeker", "exited", -9)))
            if state == "waiting":
                assert seeker_counted(False)
                assert "/axle1/seeker" in observer.get_fully_qualified_node_names()  # still there, not counted
            else:
                deadline = time.monotonic() + 1.0
                while time.monotonic() < deadline:
                    executor.spin_once(timeout_sec=0.05)
                assert seeker_counted(True) and not observer.graph.stale
        finally:
            for node in (observer, seeker, orchestrator):
                node.destroy_node()
            rclpy.try_shutdown(context=context)


def test_one_look_at_the_nodes_of_ours_serves_the_nodes_of_one_context(monkeypatch):
    """GraphView.ours asks rclpy for /hhel/published's publishers once per OURS_SHARED_FOR for all
    nodes of one context (a composed graph's 24 start-up checks asked every 20 ms each), and
    again after it; a node of another context asks its own."""
    class Context:
        """A ROS context as the view keys it (hashable, weakly referenced)."""

    now, asked = [100.0], []

    def node(context: Context, name: str) -> SimpleNamespace:
        def publishers(topic: str) -> list:
            asked.append((name, topic))
            return [SimpleNamespace(node_name=name, node_namespace="/axle1")]
        return SimpleNamespace(context=context, get_publishers_info_by_topic=publishers)

    monkeypatch.setattr(graph_module, "time", SimpleNamespace(monotonic=lambda: now[0]))  # graph.py's clock only
    shared, other = Context(), Context()
    first, second, apart = (GraphView(node(shared, "observer")), GraphView(node(shared, "seeker")),
                            GraphView(node(other, "controller")))
    assert first.ours() == second.ours() == {"/axle1/observer"}
    assert apart.ours() == {"/axle1/controller"}
    assert asked == [("observer", contract.PUBLISHED), ("controller", contract.PUBLISHED)]
    now[0] += graph_module.OURS_SHARED_FOR
    assert second.ours() == {"/axle1/seeker"} and len(asked) == 3
