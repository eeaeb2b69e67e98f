"""A controller for one axle that knows ROS 2 and the paper, not hhel: plain rclpy, standard messages.

    python examples/plain_rclpy_controller.py --ros-args -r __ns:=/axle3 -r __node:=controller

It takes the place of hhel's /axle3/controller in a running graph (start the rest with
`python -m hhel_bringup --nodes ...` leaving /axle3/controller out, same ROS_DOMAIN_ID): it reads
the axle's measurements and the observer's and seeker's outputs, joins them by header stamp,
and answers each control step with a torque command stamped like the motor state it used. The
law is the paper's ABLF anti-slip controller, eqs (40)-(45), with hhel's reading of it (k_a from
v_s*, the barrier factor clamped at 0, sat(e_2/phi) for sgn; docs/model.md), written out here as
a user porting the paper's DSP code would. With the paper scenario's values it commands exactly
what hhel's controller does, to the last bit.

Nothing of hhel is imported, and nothing hhel-specific is done: no announcement, no report. The
plant sees this node in the ROS graph, checks that it alone publishes /axle3/torque_cmd, and waits
for its commands step by step.
"""

import rclpy
from geometry_msgs.msg import AccelStamped, TwistStamped, Vector3Stamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
INPUTS = ("motor_state", "velocity", "acceleration", "mu_hat", "creep_ref")


class PlainController(Node):
    """ABLF of one axle: five inputs of a step joined by stamp -> one torque command."""

    def __init__(self):
        super().__init__("controller")
        values = {"wheel_radius": 0.625, "gear_ratio": 6.294, "motor_inertia": 11.0,  # the paper's Table 1
                  "k1": 1000.0, "k2": 1000.0, "kb": 0.01,  # section 5
                  "robust_gain": 3.0, "boundary_layer": 6.0e-3}  # hhel's F and phi (scenarios/paper.yaml)
        self.p = {name: self.declare_parameter(name, default).value for name, default in values.items()}
        self.speed_per_motor_speed = self.p["wheel_radius"] / self.p["gear_ratio"]
        self.creep_input_gain = self.p["wheel_radius"] / (self.p["motor_inertia"] * self.p["gear_ratio"])
        self.pending = {}
        self.command = self.create_publisher(JointState, "torque_cmd", RELIABLE)
        self.held = None
        self.create_timer(0.01, self.publish_held)
        self.unsubscribed = {"motor_state": ("motor_state", JointState),
                             "/locomotive/velocity": ("velocity", TwistStamped),
                             "/locomotive/acceleration": ("acceleration", AccelStamped),
                             "mu_hat": ("mu_hat", Vector3Stamped), "creep_ref": ("creep_ref", Vector3Stamped)}
        self.subscribe_timer = self.create_timer(0.05, self.subscribe_when_published)

    def subscribe_when_published(self):
        """Subscribe to each input once its publisher is in the graph. A subscription made before
        this node's participant knows the publisher can be matched by the publisher first (DDS
        matches the two ends one at a time): the plant would count it ready while it still drops
        the messages, and miss the first step. Made afterwards, it is matched on its own side
        at once."""
        for topic in [topic for topic in self.unsubscribed if self.count_publishers(topic) > 0]:
            name, kind = self.unsubscribed.pop(topic)
            self.create_subscription(kind, topic, lambda message, n=name: self.on_input(n, message), RELIABLE)
        if not self.unsubscribed:
            self.subscribe_timer.cancel()

    def on_input(self, name, message):
        """Keep one message of each input per stamp; answer once a stamp has all five."""
        stamp = (message.header.stamp.sec, message.header.stamp.nanosec)
        inputs = self.pending.setdefault(stamp, {})
        inputs[name] = message
        if len(inputs) == len(INPUTS):
            for older in [s for s in self.pending if s <= stamp]:
                del self.pending[older]
            self.answer(inputs)

    def answer(self, inputs):
        """The torque command of one step, stamped with the step's motor state. It is published
        once the publisher is matched: the plant's subscription can see this publisher before
        this publisher has matched it, and a command published before never reaches the plant."""
        motor, p = inputs["motor_state"], self.p
        creep_speed = motor.velocity[0] * self.speed_per_motor_speed - inputs["velocity"].twist.linear.x
        creep_ref, creep_ref_rate = inputs["creep_ref"].vector.x, inputs["creep_ref"].vector.y
        load_torque_hat = inputs["mu_hat"].vector.y
        error = creep_speed - creep_ref
        ka, kb = max(creep_ref, 0.0) + p["kb"], p["kb"]
        if error <= 0.0:
            barrier = p["k1"] * max(ka * ka - error * error, 0.0)
        else:
            barrier = p["k2"] * max(kb * kb - error * error, 0.0)
        saturated = min(1.0, max(-1.0, error / p["boundary_layer"]))
        demand = creep_ref_rate - p["robust_gain"] * saturated - error * barrier
        drift = -self.creep_input_gain * load_torque_hat - inputs["acceleration"].accel.linear.x
        command = JointState(header=motor.header, name=list(motor.name))
        command.effort = [(demand - drift) / self.creep_input_gain]
        if self.command.get_subscription_count() == 0:  # not matched yet: publish_held sends it
            self.held = command
            return
        self.command.publish(command)

    def publish_held(self):
        """Timer: the command held back until the publisher matched, then published."""
        if self.held is not None and self.command.get_subscription_count() > 0:
            self.command.publish(self.held)
            self.held = None


def main():
    rclpy.init()
    node = PlainController()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
