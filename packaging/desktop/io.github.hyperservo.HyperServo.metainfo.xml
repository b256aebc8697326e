<?xml version="1.0" encoding="UTF-8"?>
<component type="desktop-application">
  <id>io.github.hyperservo.HyperServo</id>
  <metadata_license>CC0-1.0</metadata_license>
  <project_license>BSD-3-Clause</project_license>
  <name>HyperServo</name>
  <summary>Learning-based visual servoing with arbitrary desired poses</summary>
  <description>
    <p>
      HyperServo is a workbench for visual servoing with a hyper-network controller
      (HPN-NC): label keypoints by clicking, train the controller in a Bullet simulation
      by imitating a PBVS teacher, and watch the camera servo to any desired pose in 3D
      and in the image. Every action also runs from the command line.
    </p>
  </description>
  <launchable type="desktop-id">io.github.hyperservo.HyperServo.desktop</launchable>
  <categories>
    <category>Science</category>
    <category>Robotics</category>
  </categories>
  <provides>
    <binary>hyperservo</binary>
  </provides>
  <releases>
    <release version="0.1.0" date="2026-12-14"/>
  </releases>
</component>
