"""A tiny ROS 2 node for test_ros2cli.py: publishers and services to introspect with ``ros2``.

Publishes ``/ros2cli_test/chatter`` (std_msgs/String, 10 Hz), ``/ros2cli_test/radio``
(poi_interfaces/RadioPacket, 10 Hz) and ``/ros2cli_test/latched`` (std_msgs/String, once,
transient_local); serves ``/ros2cli_test/get_public_key`` (poi_interfaces/GetPublicKey),
``/ros2cli_test/sign`` (poi_interfaces/Sign, echoes fields back) and
``/ros2cli_test/trigger`` (std_srvs/Trigger).  Prints ``READY`` once everything exists.
"""
import signal

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import QoSDurabilityPolicy, QoSProfile
from std_msgs.msg import String
from std_srvs.srv import Trigger

from poi_interfaces.msg import RadioPacket
from poi_interfaces.srv import GetPublicKey, Sign

PUBLIC_KEY = bytes(range(64))
ADDRESS = '0x' + 'ab' * 20


def main():
    rclpy.init()
    node = rclpy.create_node('ros2cli_fixture')
    chatter = node.create_publisher(String, '/ros2cli_test/chatter', 10)
    radio = node.create_publisher(RadioPacket, '/ros2cli_test/radio', 10)
    latched = node.create_publisher(
        String, '/ros2cli_test/latched',
        QoSProfile(depth=1, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
    latched.publish(String(data='latched hello'))
    count = [0]

    def tick():
        count[0] += 1
        chatter.publish(String(data=f'hello {count[0]}'))
        radio.publish(RadioPacket(sender=7, kind=RadioPacket.KIND_TX, payload=b'\x01\x02\xff',
                                  stamp_tick=count[0]))

    def get_public_key(request, response):
        response.public_key = PUBLIC_KEY
        response.address = ADDRESS
        return response

    def sign(request, response):
        response.ok = True
        response.error = request.robot_address
        response.certificate = bytes(reversed(bytes(request.signature)))
        response.controller_address = request.enrollment_token
        response.expiry = request.timestamp
        response.serial = request.chain_id + 1
        return response

    def trigger(request, response):
        response.success = True
        response.message = 'triggered'
        return response

    node.create_timer(0.1, tick)
    node.create_service(GetPublicKey, '/ros2cli_test/get_public_key', get_public_key)
    node.create_service(Sign, '/ros2cli_test/sign', sign)
    node.create_service(Trigger, '/ros2cli_test/trigger', trigger)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    print('READY', flush=True)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
