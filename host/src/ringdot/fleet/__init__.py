"""Vehicles and a fleet over MQTT: the broker URL and topic layout shared by a vehicle's publisher
(:class:`ringdot.localization.mqtt_sink.MqttPoseSink`, ``ringdot run --mqtt``) and the recorder
(:mod:`.recorder`, ``ringdot fleet record``). The broker (e.g. Mosquitto) is the part that scales:
ringdot only publishes and subscribes.
"""
