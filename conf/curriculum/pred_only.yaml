# @package curriculum
name: pred_only
