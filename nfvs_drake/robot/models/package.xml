<?xml version="1.0"?>
<package format="2">
  <!-- Robot models shipped with nfvs-drake; registered with Drake's PackageMap by
       nfvs_drake.robot_model.register_models so they load as package://nfvs_drake_models/... -->
  <name>nfvs_drake_models</name>
  <version>0.1.0</version>
  <description>Models that nfvs-drake's default runs need offline (KUKA LBR iiwa 14).</description>
  <maintainer email="nfvs-drake@example.org">nfvs-drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
