"""The topic interface: names (relative to the node's namespace), types and QoS."""

from __future__ import annotations

import re
from dataclasses import dataclass

from .qos import CLOCK_QOS, Qos, reliable

__all__ = ["Topic", "simulator_topics", "resolve", "namespace_problem", "WHEELS", "IMPACTS",
           "DIAGNOSTICS", "SLEEPERS", "CRIBS", "impacts_topic", "INPUT_DEPTH", "SUBSCRIBER_DEPTH",
           "TRUTH_FORCES", "TRUTH_WHEELS", "TRUTH_DEFECTS", "AEI", "STATUS", "ACK", "SITE",
           "TOPIC_DOCS"]

WHEELS = ("w1_left", "w1_right", "w2_left", "w2_right")
DIAGNOSTICS = "diagnostics"
#: the run's status under the simulator's own namespace (stepping, finished, stopped, an
#: error): what its detectors listen to, so that another site's run never ends theirs
STATUS = "simulator/status"
#: consumers in lock step publish here how far they have processed (diagnostic_msgs/KeyValue:
#: key their fully qualified name, value "<last stamp ns> <queue depth>"); the simulator keeps
#: within their depth of the slowest (flow: lockstep)
ACK = "simulator/ack"
SLEEPERS = "wayside/sleepers"
CRIBS = "wayside/cribs"
IMPACTS = "wayside/impacts"
#: a train's truth, without a topic a wheel: the contact forces of the wheels
#: simulated at each sample (JointState, names car/axle/side, effort N, position chainage m)
TRUTH_FORCES = "wayside/truth/contact_forces"
#: each wheel's passage over the zone as the simulator computed it (DiagnosticArray, a status
#: a wheel named car/axle/side), once its group of trucks has passed
TRUTH_WHEELS = "wayside/truth/wheels"
#: every wheel's defects (kind, size, shape, where on the tread) as the scenario sets them,
#: once at the run's start (DiagnosticArray, a status a wheel; transient local): the ground
#: truth a detector's scoring classifies, trucks and trains alike
TRUTH_DEFECTS = "wayside/truth/wheel_defects"
#: the site's layout: a status per sensor (kind, rail, chainage, a crib's gauge sections)
#: and one named 'site' (sleeper spacing, rail mass per metre), once at the run's start
#: (transient local): what every detector places its circuits by (``model.site``)
SITE = "wayside/site"
#: what an AEI tag reader gives: train start and end, each car as it reaches the site
AEI = "wayside/aei"
#: publishers' depth (reliable KEEP_LAST, ros2-notes: "deep enough"): one simulated second of
#: 10 kHz samples, so a subscriber may fall that far behind the simulator, which publishes
#: faster than a Python callback a message takes them, before it loses the oldest (1000 lost
#: samples at the DDS listener of test_dds once publishing got 5x faster)
INPUT_DEPTH = 10_000
#: subscribers that must not lose a sample when they fall behind the publisher (a Python
#: callback per message is slower than the simulator publishes; a KEEP_LAST 1000 reader then
#: drops the oldest samples: measured, a run's first 444 samples of every topic). History
#: depth is not part of QoS matching, so this reader matches the publishers' depth-1000 ones.
SUBSCRIBER_DEPTH = 100_000


@dataclass(frozen=True)
class Topic:
    name: str       # absolute, resolved
    type: str       # pkg/msg/Type
    qos: Qos


_TOKEN = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def namespace_problem(namespace: str) -> str | None:
    """Why ``namespace`` is not a valid ROS 2 namespace ('rail_dyn', '/a/b'), or None."""
    tokens = namespace.strip().strip("/").split("/")
    if namespace.strip() in ("", "/"):
        return None  # the root namespace
    for t in tokens:
        if not _TOKEN.fullmatch(t) or "__" in t:
            return (f"token {t!r}: a namespace is '/'-separated tokens of letters, digits and "
                    f"single underscores, each starting with a letter (e.g. rail_dyn, /site/a)")
    return None


def resolve(namespace: str, relative: str) -> str:
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{relative}"


def impacts_topic(namespace: str) -> Topic:
    return Topic(resolve(namespace, IMPACTS), "diagnostic_msgs/msg/DiagnosticArray",
                 Qos(reliability="reliable", durability="transient_local", depth=100))


def simulator_topics(namespace: str, rail_sensors, sleeper_sensors, crib_sensors=(),
                     train: bool = False) -> dict[str, Topic]:
    """Key -> Topic for the simulator's outputs; keys are the relative names. A train
    (``train``) has the truth and AEI topics instead of a contact-force topic a wheel."""
    t = {"/clock": Topic("/clock", "rosgraph_msgs/msg/Clock", CLOCK_QOS)}
    for w in ([] if train else WHEELS):
        rel = f"wheels/{w}/contact_force"
        t[rel] = Topic(resolve(namespace, rel), "geometry_msgs/msg/WrenchStamped",
                       reliable(INPUT_DEPTH))
    latched = Qos(reliability="reliable", durability="transient_local", depth=1000)
    t[TRUTH_DEFECTS] = Topic(resolve(namespace, TRUTH_DEFECTS),
                             "diagnostic_msgs/msg/DiagnosticArray", latched)
    t[SITE] = Topic(resolve(namespace, SITE), "diagnostic_msgs/msg/DiagnosticArray", latched)
    if train:
        t[TRUTH_FORCES] = Topic(resolve(namespace, TRUTH_FORCES), "sensor_msgs/msg/JointState",
                                reliable(INPUT_DEPTH))
        for rel in (TRUTH_WHEELS, AEI):  # late joiners get the whole train's so far
            t[rel] = Topic(resolve(namespace, rel), "diagnostic_msgs/msg/DiagnosticArray",
                           Qos(reliability="reliable", durability="transient_local",
                               depth=1000))
    for s in list(rail_sensors) + [c.name for c in crib_sensors]:
        rel = f"wayside/{s}/imu/data_raw"
        t[rel] = Topic(resolve(namespace, rel), "sensor_msgs/msg/Imu", reliable(INPUT_DEPTH))
    if sleeper_sensors:
        t[SLEEPERS] = Topic(resolve(namespace, SLEEPERS), "sensor_msgs/msg/JointState",
                            reliable(INPUT_DEPTH))
    if crib_sensors:
        t[CRIBS] = Topic(resolve(namespace, CRIBS), "sensor_msgs/msg/JointState",
                         reliable(INPUT_DEPTH))
    # /diagnostics is absolute: the ROS convention diagnostic_aggregator listens to; the
    # same status on the namespaced topic is the one this site's listeners take
    t[DIAGNOSTICS] = Topic("/diagnostics",
                           "diagnostic_msgs/msg/DiagnosticArray", reliable(10))
    t[STATUS] = Topic(resolve(namespace, STATUS), "diagnostic_msgs/msg/DiagnosticArray",
                      reliable(10))
    return t


#: what each topic carries, by name relative to the namespace (``*``: one sensor's name);
#: the reference page (docs/reference/topics.md) is made from it
TOPIC_DOCS = {
    "/clock": "simulated time",
    "wheels/*/contact_force": "`wrench.force.z`: the wheel's normal contact force, N "
                              "(compression positive, the rail's push on the wheel), frame "
                              "`<wheel>_contact`; w1 is the leading wheelset",
    "wayside/*/imu/data_raw": "rail acceleration (`linear_acceleration.z`, z up, m/s^2) of a "
                              "rail accelerometer or a crib's accelerometer; orientation and "
                              "angular velocity unreported (covariance[0] = -1)",
    SLEEPERS: "per instrumented sleeper and rail seat (`sleeper_2/left`, ...): position = "
              "rail-seat displacement (m, z up), velocity (m/s), effort = rail-seat (pad) "
              "force (N, compression positive)",
    CRIBS: "per crib circuit (`crib_3_left`, ...): effort = vertical load on the rail between "
           "the crib's two shear gauges (N)",
    STATUS: "the run's status: `stepping`, then `finished`, `stopped` (WARN) or why it "
            "diverged (ERROR), with simulated time, dt, steps, the scenario and, at the end, "
            "`samples_published`; what detectors listen to",
    "/diagnostics": "the same status on the absolute name diagnostic_aggregator listens to, "
                    "`hardware_id` = the simulator's fully qualified node name",
    SITE: "the site's layout, once at the start: a status a sensor (kind, rail, chainage, a "
          "crib's gauge sections) and one named `site` (sleeper spacing, rail mass)",
    TRUTH_DEFECTS: "every wheel's defects (kind, size, shape, place on the tread), once at the "
                   "start: the truth a detector's scoring classifies",
    TRUTH_FORCES: "a train: the contact forces of the wheels simulated at each sample "
                  "(names `car/axle/side`, effort N, position chainage m)",
    TRUTH_WHEELS: "a train: each wheel's passage over the zone as simulated (true peak, "
                  "nominal, level), once its group of trucks has passed",
    AEI: "a train: what an AEI tag reader gives (train start, each car as it reaches the "
         "site, train end)",
    IMPACTS: "the impact detector's verdicts: a status a wheel passage (wheel_id, side, "
             "peak_kn, nominal_kn, impact_ratio, speed_kmh, time_s; OK, WARN at 65 kips or "
             "ratio 3, ERROR at 90 kips), then a run summary",
    ACK: "consumers in lock step: key their name, value `\"<last stamp ns> <queue depth>\"`",
}
