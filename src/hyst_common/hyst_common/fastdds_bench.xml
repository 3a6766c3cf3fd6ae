<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS defaults of the hysteresis bench (loaded through
  FASTRTPS_DEFAULT_PROFILES_FILE; see hyst_common/domains.py).

  * UDPv4 sockets of 4 MiB (the kernel's default is 208 KiB, about a hundred
    bench messages): a recorder process that is not scheduled for a few
    milliseconds while the loop runs at thousands of messages per second
    would otherwise lose datagrams at its socket.
  * A heartbeat every 20 ms (Fast DDS: 3 s). A reliable reader asks for a
    lost sample only when a heartbeat tells it what it lacks, and holds every
    later sample until the repair; with 3 s the plant's final wait for
    acknowledgements (bench.final_ack_timeout_s, 2 s) ended before any
    repair, and a recorder that had lost a datagram lost the rest of the run.
    hyst_lockstep_loss compares the bench with and without this file.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hyst_bench_udpv4</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hyst_bench_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>hyst_bench_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <data_writer profile_name="hyst_bench_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>20000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
