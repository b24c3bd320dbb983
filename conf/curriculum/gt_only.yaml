# @package curriculum
name: gt_only
