<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fault tests only: a participant lease of 2 s (FastDDS default 20 s), so a killed node leaves
     the ROS graph of the others within ~2 s instead of ~20 s. Loaded through
     FASTRTPS_DEFAULT_PROFILES_FILE; rmw_fastrtps honours it with localhost discovery. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="hrc_fault_tests_short_lease" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>2</sec></leaseDuration>
          <leaseAnnouncement><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
